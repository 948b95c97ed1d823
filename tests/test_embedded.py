"""Embedded-grade checks of the generated C (``maglev_sym.embedded``, docs/EMBEDDED.md).

* the float variant is single precision (lexically, with the host compilers' strict
  float warnings, and in the Cortex-M object code);
* the float-versus-double error stays inside the documented bound
  ``|f_float - f_double| <= 2^-24 m`` (``m``: running error scale of the generated
  algorithm, ``maglev_sym.embedded.precision``) on admissible sets and along the
  paper's closed-loop trajectories, and the criterion is sharp;
* cross-compilation (skipped, with the reason, when the tools are not installed; CI
  installs them).

The sanitizer driver and the fuzzer are in tests/test_embedded_sanitize.py, the
processor-in-the-loop run in tests/test_embedded_pil.py, the static analysis in
tests/test_embedded_static.py (one file each, so that pytest-xdist runs them side by side).
"""

from __future__ import annotations

import re
import shutil

import numpy as np
import pytest

from maglev_sym.embedded import api, single, toolchain
from maglev_sym.embedded import precision as P
from maglev_sym.embedded import precision_sets as S
from maglev_sym.embedded.toolchain import generated_dir, newlib_installed

ARM_REASON = ("arm-none-eabi-gcc with newlib not installed "
              "(apt-get install -y gcc-arm-none-eabi libnewlib-arm-none-eabi)")
need_arm = pytest.mark.skipif(not newlib_installed(), reason=ARM_REASON)

N_POINTS = 5000


@pytest.fixture(scope="module")
def admissible():
    return S.admissible_sets(N_POINTS)


@pytest.fixture(scope="module")
def trajectories():
    return S.trajectory_sets()


# ------------------------------------------------------------------ float vs double

def test_every_generated_function_is_enumerated():
    """The precision measurement, PIL and the fuzz harness take their function list from
    generated/manifest.json (the header's X-macro): the same names, in the same order,
    with the manifest's output counts."""
    import json

    from maglev_sym.embedded import fuzz

    man = json.loads((generated_dir() / "manifest.json").read_text())
    names = [f["name"].removeprefix(man["prefix"]) for f in man["functions"]]
    assert api.function_names() == names and set(P.kernels()) == set(names)
    assert [f.n_out for f in api.functions()] == [len(f["outputs"]) for f in man["functions"]]
    ticks = [f["name"].removeprefix(man["prefix"]) for f in man["tick_functions"]]
    assert api.tick_function_names() == ticks and len(ticks) > 0
    assert len(fuzz.counted_names()) == 4 * len(names) + 2 * len(ticks)
    assert set(n for n, _ in S.admissible_sets(4)) == set(names)


#: C harnesses written once against the X-macro: no function of the manifest is named
#: in them (pil_main.c / pil_loop.c name only the recorded closed loop's nested
#: controller, its sine reference and the plant vector field)
X_MACRO_HARNESSES = ["fuzz_harness.c", "sanitize_driver.c", "sanitize_impl.h",
                     "footprint_main.c", "harness.h", "pil_main.c"]
SCENARIO = {"pil_main.c": {"nested"}}


def _c_code(text):
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return re.sub(r'"(?:\\.|[^"\\])*"', '""', text)


@pytest.mark.parametrize("name", X_MACRO_HARNESSES)
def test_c_harnesses_keep_no_function_list(name):
    from maglev_sym.embedded.toolchain import EMBEDDED_DIR

    code = _c_code((EMBEDDED_DIR / name).read_text())
    named = {n for n in api.function_names()
             if re.search(rf"\bmaglevf?_{n}(_batch)?\b|\bHN_{n}\b", code)}
    assert named <= SCENARIO.get(name, set()), f"{name} names {sorted(named)}"
    assert "MAGLEV_FOR_EACH_FUNCTION" in code or name == "harness.h" and "FOR_EACH" in code


def test_no_plant_number_or_gain_rule_typed_in_embedded():
    """The plant numbers are declared once (plants/beam_balance.py); the gain rule once
    (controllers/nested.py): neither is typed in maglev_sym/embedded."""
    from maglev_sym.embedded.toolchain import EMBEDDED_DIR
    from maglev_sym.runtime.parameters import PlantParams

    typed = ["9.9081", "0.2703", "1.999999999998", "1 - 1e-12", "1e-12)", "2.0 * beta",
             "2 * beta"]
    files = [p for p in sorted(EMBEDDED_DIR.iterdir()) if p.suffix in (".py", ".c", ".h")]
    assert len(files) > 10
    for p in files:
        code = p.read_text()
        for num in typed + [repr(v) for v in PlantParams().as_array() if v not in (0.2, 0.01)]:
            assert num not in code, f"{p.name} types {num}"


def test_invalid_vectors_are_rejected_by_both_variants():
    """harness_cases' invalid vectors violate a declared constraint each, and both
    libraries reject them (MAGLEV_ERR_PARAM); the wrapper-check cases give their status."""
    from maglev_sym.embedded import cases, points
    from maglev_sym.runtime.bindings import load_library
    from maglev_sym.spec.status import Status

    inv = cases.invalid_vectors()
    kinds = {i.kind for i in inv}
    # the manifest's validated kinds and the tick period of the *_ticks entry points
    from maglev_sym.references import TICK

    assert kinds == {k for k, v in api.vector_kinds().items() if v["validated"]} | {"tick"}
    from maglev_sym.codegen.kinds import arg_kinds

    ak = arg_kinds(api.plant())
    for i in inv:
        vec = ak[i.kind].vector if i.kind != "tick" else TICK
        n_bad = sum(bool(b[0]) for _, b in vec.violations(np.array([i.values])))
        # a zero field may break a second relation (K = 0: alpha*K < 2*beta); the others
        # violate exactly the one they were drawn for
        assert n_bad == 1 if "violates" in i.what else n_bad >= 1, i
    assert any("alpha" in i.what for i in inv)  # the non-positivity rule of the gains
    libs = [load_library(), load_library(precision="float")]
    params = points.parameter_values()
    dflt = api.header_defaults()
    for f in api.functions():
        base = [dflt[k] for k in f.args]
        for lib in libs:
            assert lib.batch(f.name, *base, check=False)[1][0] == Status.OK, f.name
        for i in inv:
            if i.kind not in f.args:
                continue
            row = list(base)
            row[f.arg(i.kind)] = list(i.values)
            for lib in libs:
                st = lib.batch(f.name, *row, check=False)[1][0]
                assert st == Status.ERR_PARAM, (f.name, i.what, st)
        for sc in cases.special_cases():
            if sc.fn != f.name:
                continue
            row = [list(v) for v in base]
            row[sc.arg][sc.elem] = sc.value
            for lib in libs:
                st = lib.batch(f.name, *row, check=False)[1][0]
                assert st == Status[sc.status], (f.name, sc.what, st)
    assert params["plant"].tolist() == dflt["plant"]


def test_stage_roles_come_from_the_manifest():
    from maglev_sym.embedded import cases

    roles = cases.stage_roles()
    stages = [f.name for f in api.functions() if "umax" in f.args and "x" in f.args]  # (x, z): no stage role
    assert [r.stage for r in roles] == stages and stages
    for r in roles:
        st, c, rhs = api.function(r.stage), api.function(r.ctrl), api.function(r.rhs)
        assert c.outputs == ("u",) and st.args[r.ctrl_plant_arg] == "plant_ctrl"
        assert [st.args[i] for i in r.ctrl_from] == [
            "plant_ctrl" if k == "plant" else k for k in c.args]
        assert "u" in rhs.args and r.low_gain_elem >= 0


#: (function, set) pairs of P.admissible_sets (the references have no near-singular set)
PAIRS = [(n, s) for s in S.SETS for n in api.function_names()
         if not (s == "near_singular" and not S.depends_on_state(n))]


@pytest.mark.parametrize("name, set_name", PAIRS)
def test_float_error_within_documented_bound(admissible, name, set_name):
    c = P.compare(name, admissible[(name, set_name)], set_name)
    assert c.evaluator_dev == 0, "running-error evaluator differs from the double C"
    assert c.max_ratio <= P.RATIO_BOUND, (
        f"{name} on {set_name}: |f_float - f_double| = {c.max_ratio:.3g} x 2^-24 m > bound")
    assert c.n_status_unexplained == 0, (
        f"{name}: {c.n_status_unexplained} status codes differ away from any threshold")
    assert c.n_ok >= 0.95 * c.n, f"{name}: only {c.n_ok} of {c.n} points compared"


@pytest.mark.parametrize("name", ["lqr", "lqr_deviation", "stage_lqr"])
def test_float_sets_draw_only_realisable_references(admissible, name):
    """The LQR takes the flat inverse at the reference: it needs a real reference current,
    W* = y*'' + alpha2 cos y* >= 0 (by hand, alpha2 = m g r / J of the controller's model).
    Every set keeps only such references, so all points are compared; the unconstrained
    draws of the references violate it at > 1 % of the points, where both variants return
    the overflow status (kills dropping the redraw: the set then loses ~6 % of its points)."""
    from sampling import alpha2

    ld, _ = P.libraries()
    for set_name in S.SETS:
        args = admissible[(name, set_name)]
        ref = args[1]
        model = args[3] if name.startswith("stage_") else args[2]
        assert np.all(ref[:, 2] + alpha2(model) * np.cos(ref[:, 0]) >= 0), set_name
        assert np.all(ld.batch(name, *args, check=False)[1] == 0), set_name
        raw = S.random_references(np.random.default_rng(1), len(ref))
        assert np.mean(raw[:, 2] + alpha2(model) * np.cos(raw[:, 0]) < 0) > 0.01


def test_float_error_along_closed_loop_trajectories(trajectories):
    sets, runs = trajectories
    assert len(runs) == 8
    for (name, label), inputs in sets.items():
        c = P.compare(name, inputs, label)
        assert c.evaluator_dev == 0
        assert c.max_ratio <= P.RATIO_BOUND, f"{name} along {label}: ratio {c.max_ratio:.3g}"
        assert c.n_status_unexplained == 0


def test_float_controller_on_the_issues_run(trajectories):
    """The paper's sine tracking from equilibrium (x0 = (0.4, 0, i_eq)): the float
    voltage, input rounding included, is within 1e-6 of the double one (measured
    3.4e-7, kappa <= 37; docs/EMBEDDED.md section 2)."""
    sets, runs = trajectories
    label = "nested sine, x0 = (0.4, 0, i_eq)"
    (_, _, _, _), res = runs[label]
    assert res.completed
    inputs = sets[("nested", label)]
    ld, lf = P.libraries()
    uf, sf = lf.batch("nested", *P.to_float_inputs(inputs))
    ud, sd = ld.batch("nested", *inputs)
    rel = np.abs(uf[:, 0].astype(float) - ud[:, 0]) / np.abs(ud[:, 0])
    assert rel.max() <= 1e-6
    c = P.compare("nested", inputs, label)
    assert c.max_kappa <= 100


def test_bound_criterion_is_sharp():
    """A real discrepancy (the beam mass off by a relative 1e-4, about 1700 float ulp, in the
    float call) violates the bound at most points: the criterion is not vacuous.  (Not at
    all: where a saturation is active the mass does not enter u.)"""
    rng = np.random.default_rng(7)
    inputs = S.inputs_for("nested", rng, 2000, False, False)
    ld, lf = P.libraries()
    xf = P.to_float_inputs(inputs)
    bad = [a.copy() for a in xf]
    bad[2][:, 3] *= np.float32(1 + 1e-4)  # beam mass m
    uf, sf = lf.batch("nested", *bad, check=False)
    ud, sd = ld.batch("nested", *[a.astype(float) for a in xf], check=False)
    _, m, _ = P.running_error(P.kernels()["nested"], [a.astype(float) for a in xf])
    ok = (sf == 0) & (sd == 0)
    ratio = np.abs(uf[ok, 0] - ud[ok, 0]) / (P.U_FLOAT * m[ok, 0])
    assert np.mean(ratio > P.RATIO_BOUND) > 0.5


@pytest.mark.parametrize("arg, hit", [(3, [2, 3]), (2, [1])])
def test_bound_criterion_is_sharp_for_the_fused_stage(arg, hit):
    """The beam mass off by 1e-4 in the float call: in the controller's model (plant_ctrl)
    it moves u and xdot3 (not at points where a saturation or the limit is active), in the
    simulated plant it moves xdot2 (at every point); the other outputs stay in the bound."""
    rng = np.random.default_rng(7)
    inputs = S.inputs_for("stage_nested", rng, 2000, False, False)
    ld, lf = P.libraries()
    xf = P.to_float_inputs(inputs)
    bad = [a.copy() for a in xf]
    bad[arg][:, 3] *= np.float32(1 + 1e-4)
    of, sf = lf.batch("stage_nested", *bad, check=False)
    od, sd = ld.batch("stage_nested", *[a.astype(float) for a in xf], check=False)
    _, m, _ = P.running_error(P.kernels()["stage_nested"], [a.astype(float) for a in xf])
    ok = (sf == 0) & (sd == 0) & np.isinf(xf[5][:, 0])  # no voltage limit (+inf)
    assert ok.sum() > 500
    err = np.abs(of[ok].astype(float) - od[ok])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(err == 0, 0.0, err / (P.U_FLOAT * m[ok]))
    frac = np.mean(ratio > P.RATIO_BOUND, axis=0)
    assert all(frac[j] > 0.5 for j in hit), frac
    assert all(frac[j] == 0 for j in range(4) if j not in hit), frac


# ------------------------------------------------------------------ single precision

def test_float_source_is_single_precision_lexically():
    res = single.lexical_float_check()
    assert res.passed, (res.unsuffixed[:5], res.double_tokens, res.double_libm)
    assert res.literals > 0 and res.float_libm.get("sinf", 0) > 0
    # the scanner sees double code for what it is
    dbl = single.lexical_float_check(generated_dir() / "maglev.c")
    assert not dbl.passed and dbl.double_tokens > 0


def test_float_variant_compiles_clean_with_float_warnings_on_host():
    res = single.host_compile_checks()
    assert res, "no host C compiler (gcc or clang)"
    bad = {k: v[1] for k, v in res.items() if not v[0]}
    assert not bad, bad


@need_arm
@pytest.mark.parametrize("target", list(toolchain.TARGETS))
def test_cross_compile_float_has_no_double_precision_calls(target, tmp_path):
    from maglev_sym.embedded.cross import build_object

    f = build_object(target, "float", tmp_path)
    assert f.double_calls == [], f"{target}: the float object calls {f.double_calls}"
    assert {"sinf", "cosf"} <= set(f.undefined)
    d = build_object(target, "double", tmp_path)
    assert any(s.startswith("__aeabi_d") for s in d.double_calls)  # the check can fail
    assert f.stack["nested"][0] > 0 and f.function_sizes["nested"] > 0


@need_arm
def test_iso_c99_build_has_no_fused_multiply_add(tmp_path):
    assert single.fma_count("c99", out=tmp_path) == 0
    assert single.fma_count("gnu99", out=tmp_path) > 0  # why G6 matters


def test_harnesses_select_the_default_plants_files(tmp_path):
    """Other plants' files in generated/ (ball*.c ...) are never picked up by a harness:
    each takes its sources from the default plant's file stem; the static analysis takes
    every registered plant's API and firmware API and nothing else (kills a list that
    drops the firmware files, or picks up a file of another stem)."""
    from maglev_sym.embedded.static_analysis import analysed_sources
    from maglev_sym.plants import default_plant, plants

    g = tmp_path / "g"
    shutil.copytree(generated_dir(), g)
    (g / "aaa.c").write_text("#error not the API\n")
    (g / "aaa_f32.c").write_text("#error not the API\n")
    stem = default_plant().file_stem
    src = api.sources(g)
    assert {k: p.name for k, p in src.items() if k in ("double", "float", "sim")} == {
        "double": f"{stem}.c", "float": f"{stem}_f32.c", "sim": f"{stem}_sim.c"}
    # the static analysis takes every registered plant's API and firmware API (the
    # firmware C), default plant first, and never a file of another stem
    others = sorted({p.file_stem for p in plants().values()} - {stem})
    assert [p.name for p in analysed_sources(g)] == [
        f"{s}{x}.c" for s in [stem, *others] for x in ("", "_f32", "_fw", "_fw_f32")]
    assert single.lexical_float_check(src["float"]).passed
