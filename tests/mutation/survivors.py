"""Why each surviving mutant of ``make mutation`` survives: ident -> :class:`Argued`.

Filled in by hand after a run.  A survivor is either equivalent (no observable behaviour
changes) or a test hole; a hole gets a test (then the survivors are re-run with
``--rerun-survivors`` and the entry is removed).  Every argument of equivalence names a
CHECK, which ``tests/mutation/run.py`` verifies before it counts the survivor as
equivalent:

* :data:`SAME_C`: the runner regenerated the C from the mutated package and found it
  byte-identical to the committed C (the outcome's detail says so); the Python twin is
  lambdified from the same spec expressions, and the Python tests of the derivation
  passed;
* a pytest node id: a test, part of ``make test``, that pins the premise of the argument
  (for instance that the changed branch is unreachable); the runner runs it on the
  unmutated repository and counts the survivor only if it passes.

Entries of mutants that did not survive are not shown.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mutants import _c_bodies

#: check: the regenerated C is byte-identical (verified by the runner, per mutant)
SAME_C = "same C"

_SIM_REL = "generated/maglev_sim.c"
_SIM_TEXT = (Path(__file__).resolve().parents[2] / _SIM_REL).read_text()
_BODIES = _c_bodies(_SIM_TEXT)


def _sites(functions, needle: str) -> list[tuple[str, int]]:
    """(C function, line) of every line of generated/maglev_sim.c, in one of ``functions``
    (names; a name ending in ``*`` is a prefix), that contains ``needle``: the mutants'
    idents name the line, so the arguments below follow the generated file instead of
    numbers that move with every change of the generator."""
    out = []
    for name, (a, b) in _BODIES.items():
        if not any(name == f or (f.endswith("*") and name.startswith(f[:-1]))
                   for f in functions):
            continue
        pos = _SIM_TEXT.find(needle, a, b)
        while pos >= 0:
            out.append((name, _SIM_TEXT.count("\n", 0, pos) + 1))
            pos = _SIM_TEXT.find(needle, _SIM_TEXT.find("\n", pos) + 1, b)
    if not out:
        raise LookupError(f"{_SIM_REL}: no line with {needle!r} in {functions}")
    return out


def _py_line(rel: str, needle: str) -> int:
    """The line (1-based) of ``rel`` (a package file) holding ``needle``: the Python
    mutants' idents name the line, so the keys below follow the source."""
    lines = (Path(__file__).resolve().parents[2] / rel).read_text().splitlines()
    hits = [i + 1 for i, ln in enumerate(lines) if needle in ln]
    if not hits:
        raise LookupError(f"{rel}: no line with {needle!r}")
    return hits[0]


_FLAT_REL = "maglev_sym/symbolic/flatness.py"
_LOWER = _py_line(_FLAT_REL, "lower = dict(zip(X[:-1], FLAT[:-1]))")
_SOLVE = _py_line(_FLAT_REL, "sols = sp.solve(sp.Eq(F[-1], FLAT[-1])")
_ERR_REF = _py_line("maglev_sym/controllers/base.py", "- REF[1:n + 1, 0]")
_DSQ = _py_line(_FLAT_REL, "if float(dsq) > 0 else")
_SAT_MAX = _py_line("maglev_sym/controllers/base.py", "return sp.Min(sp.Max(s, -level), level)")


@dataclass(frozen=True)
class Argued:
    """Why one survivor survives.

    Attributes
    ----------
    reason : str
        Starts with ``equivalent:`` when the mutant cannot change any behaviour.
    check : str
        :data:`SAME_C`, or a pytest node id (``tests/test_x.py::test_y``) backing the
        argument; empty for a survivor that is a test hole.
    """

    reason: str
    check: str = ""

    @property
    def equivalent(self) -> bool:
        return self.reason.startswith("equivalent") and bool(self.check)


#: i_pos = x3 > 0 -> x3 >= 0 in a loop: the premise, checked by the named test
_I_POS = Argued(
    "equivalent: i_pos = x3 >= 0 instead of x3 > 0 differs only at x3 = 0 exactly, where "
    "p = 0 and the stage has already stopped the run with status 4 (zero current).",
    "tests/test_mutation_premises.py::test_zero_current_stops_before_the_sign_test")

#: g_pos = gap > 0 -> gap >= 0: at gap = 0 the run has stopped with status 3 (checked)
_G_POS = Argued(
    "equivalent: g_pos = gap >= 0 instead of gap > 0 differs only at a zero gap: at a "
    "singular one the stage has already stopped the run with status 3 (|sin x1| < SIN_MIN), "
    "and at a removable one (gap_l = 0) g_pos is not read (gap_crossed tests gap_l first).",
    "tests/test_mutation_premises.py::test_zero_gap_stops_before_the_sign_test")

#: the loop's sign tests (the continuous-time loop of the regular form: i_pos, then g_pos)
_SIGN_TESTS = {
    f"{_SIM_REL}:{fn} line {line}: comparison > -> >=": arg
    for needle, arg in (("i_pos = x[", _I_POS), ("g_pos = o[", _G_POS))
    for fn, line in _sites(["maglev_sim_ct_loop"], needle)}

_SAME = Argued(
    "equivalent: the call is nominal = maglev_sim_same(plant_sim, plant_ctrl, n), which tests "
    "a[i] < b[i] || a[i] > b[i] for every i: symmetric in a and b, so the same kernel is "
    "chosen.",
    "tests/test_mutation_premises.py::test_nominal_test_is_symmetric_in_its_two_vectors")

_NOM_CALL = Argued(
    "equivalent: the call is a nominal kernel maglev_sim_pre_<controller>_nom, reached only "
    "when nominal = maglev_sim_same(plant_sim, plant_ctrl) holds, i.e. every value compares "
    "equal; the API passes only positive normal numbers (checked), for which that means the "
    "same double, so the kernel reads the same numbers.  A direct C call with NaN, zero or a "
    "negative value gets status 1 or 2 from the parameter check, and the loop stops at row 0 "
    "before it uses the kernel's output.",
    "tests/test_mutation_premises.py::test_the_simulator_sees_only_positive_normal_parameters")

_METRICS_HOLE = Argued(
    "a test hole, not equivalent: metrics[1] = rows >= 0 ? sqrt(sum_e2 / rows) : NAN gives "
    "the same NaN for a run that logged no row (sum_e2 = 0, 0.0 / 0.0 is NaN; "
    "tests/test_simulation.py::test_a_run_stopped_at_t0_has_nan_error_metrics checks the "
    "value for every loop), but the division raises FE_INVALID, and no test checks the FP "
    "flags of a run stopped at its first evaluation.")

_EXPAND_REL = "maglev_sym/sweeps/expand.py"
_EXPAND_TEXT = (Path(__file__).resolve().parents[2] / _EXPAND_REL).read_text()
#: the line of the equilibrium-current check (the ident names it)
_COS_LINE = _EXPAND_TEXT[:_EXPAND_TEXT.index("np.flatnonzero(np.cos(x1) < 0)")].count("\n") + 1

#: X[:-1] or FLAT[:-1] -> [:1] in lower (either -1): {x1: F1} instead of {x1: F1, x2: F2}
_LOWER_ARG = Argued(
    "equivalent for both registered plants: lower = {x1: F1} instead of {x1: F1, "
    "x2: F2}; it is substituted into the current branches, the gap and F_n at zero "
    "current, which depend on x1 and the current only (the force does not depend "
    "on the velocity), so the derivation's outputs are unchanged.  It would matter "
    "for a plant whose F_n depends on x2 .. x_{n-1}.", SAME_C)


WHY: dict[str, Argued] = {
    f"{_EXPAND_REL}:_initial_state line {_COS_LINE}: np.cos(x1) < 0 -> np.cos(x1) <= 0":
        Argued("equivalent: the comparisons differ only where cos x1 = 0 exactly, i.e. at an "
               "odd multiple of pi/2, which no double is; the doubles nearest one have a "
               "cosine of about 1e-16 or more, a normal number that numpy's cos does not "
               "round to 0, so the same angles are refused.",
               "tests/test_sweep_axes.py::test_no_double_angle_has_a_zero_cosine"),
    **_SIGN_TESTS,
    **{f"{_SIM_REL}:{fn} line {line}: plant_sim and plant_ctrl swapped in a call": _SAME
       for fn, line in _sites(["maglev_simulate"], "nominal = maglev_sim_same(plant_sim, ")},
    **{f"{_SIM_REL}:{fn} line {line}: plant_sim -> plant_ctrl in a call": _NOM_CALL
       for fn, line in _sites(["maglev_simulate"], "_nom(plant_sim, gains, q);")},
    **{f"{_SIM_REL}:{fn} line {line}: comparison > -> >=": _METRICS_HOLE
       for fn, line in _sites(["maglev_sim_ct_loop"], "metrics[1] = rows > 0")},
    f"{_FLAT_REL}:derive line {_DSQ}: float(dsq) > 0 -> float(dsq) >= 0":
        Argued("equivalent: the two comparisons differ only at dsq = 0, and dsq (half the "
               "second derivative of F_n in the current at the nominal point, over x_n) is "
               "nonzero for every registered plant: F_n depends on the current.",
               "tests/test_mutation_premises.py::test_the_current_gain_of_every_plant_is_"
               "nonzero_at_its_nominal_point"),
    f"{_FLAT_REL}:derive line {_SOLVE}: sp.Eq(...): first two arguments swapped":
        Argued("equivalent: sp.solve(Eq(F_n, F), x_n) and sp.solve(Eq(F, F_n), x_n) solve the "
               "same equation F_n - F = 0 (up to sign) for the current: the same two branches, "
               "so the derivation's outputs are unchanged.", SAME_C),
    **{f"{_FLAT_REL}:derive line {_LOWER}: -1 -> drop the minus{n}": _LOWER_ARG
       for n in ("", " (#2)")},
    f"maglev_sym/controllers/base.py:error_derivatives line {_ERR_REF}: in n + 1: constant 1 "
    "-> 2":
        Argued("equivalent: REF is the column (y*, y*', ..., y*^(n)) of n + 1 rows, so "
               "REF[1:n + 2, 0] is clamped to REF[1:n + 1, 0] (a slice's end past the last "
               "row is the last row): the same error derivatives.", SAME_C),
    f"maglev_sym/controllers/base.py:sat line {_SAT_MAX}: sp.Max(...): first two arguments "
    "swapped":
        Argued("equivalent: max(s, -level) = max(-level, s), and SymPy orders the arguments "
               "of Max canonically, so the derivation and the regenerated C are unchanged.",
               SAME_C),
}
