"""The C contract survives its build flags and bad inputs (issue 15, items 4 and 5).

A small C harness, compiled here against ``generated/maglev.c`` and ``maglev_f32.c``
with the library's strict flags, calls the public API on rejected inputs and reports,
for every call: the status, whether the outputs (pre-filled with a sentinel) are
untouched, the floating-point exception flags ``FE_DIVBYZERO | FE_INVALID`` raised by
the call (``fetestexcept``) and ``errno``.  The expected statuses are the documented
contract (README, ``maglev.h``), written here, not read from the generator.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from maglev_sym import PlantParams
from maglev_sym.controllers import controllers
from maglev_sym.embedded.compile_cache import compile_object, link
from maglev_sym.runtime.build import STRICT_FLAGS, find_compiler

REPO = Path(__file__).resolve().parents[1]
GEN = REPO / "generated"
MANIFEST = json.loads((GEN / "manifest.json").read_text())
#: the harness's output buffer: the longest output of any function (a fixed 8 overflowed
#: the 14 outputs of nested_integral_lyapunov, unnoticed while every call shared main())
NOUT = max(len(f["outputs"]) for f in MANIFEST["functions"])
OK, NONFINITE, PARAM, SINGULAR, LOW_GAIN, DOMAIN, OVERFLOW, NULL = range(8)
#: functions with a linearizing input (|p| >= P_MIN is checked)
LOW_GAIN_FUNCTIONS = {"nested", "sliding", "nested_lyapunov", "sliding_surface",
                      "stage_nested", "stage_sliding",
                      # the baselines (docs/CONTROLLERS.md): the same linearizing input
                      "linearizing", "lqr", "sliding_bl", "linearizing_lyapunov",
                      "lqr_deviation", "sliding_bl_surface", "stage_linearizing", "stage_lqr",
                      "stage_sliding_bl",
                      # integral action on the nested law: the same linearizing input
                      "nested_integral", "nested_integral_lyapunov", "stage_nested_integral",
                      # super-twisting on the flat error chain: the same linearizing input
                      "super_twisting", "super_twisting_surface", "stage_super_twisting",
                      # the runtime limits (docs/C_CONTRACT.md): |p| >= limits.p_min
                      "nested_limited", "sliding_limited", "linearizing_limited",
                      "lqr_limited", "sliding_bl_limited", "nested_integral_limited",
                      "super_twisting_limited"}
NOMINAL = {"x": [0.4, 0.1, 5.46], "u": [1.0], "t": [0.5],
           "plant": [9.9081e-06, 0.01, 0.2, 0.6, 9.81, 0.009, 0.2703, 4.5],
           "F": [0.4, 0.1, -0.00974535482375849], "bezier": [-0.1, 0.4, 0.0, 7.0],
           "sine": [0.4, 0.1, math.pi / 4], "ref": [0.4, 0.1, -0.00974535482375849, 0.0],
           "nested": [1.0, 3.0, 1.5, 1.0], "sliding": [20.0, 36.0, 24.0], "umax": [20.0],
           }
#: the limits' layout as the manifest publishes it (the rules in _cases are the contract);
#: nominal: the defaults, with a finite voltage limit of 20 V
LIMIT_FIELDS = MANIFEST["vectors"]["limits"]["fields"]
LIMIT_INDEX = {f["name"]: f["index"] for f in LIMIT_FIELDS}
NOMINAL["limits"] = [20.0 if f["default"] == "inf" else f["default"] for f in LIMIT_FIELDS]
NOMINAL["plant_ctrl"] = NOMINAL["plant"]
# the baselines' gains (inputs, not expected values): their declared defaults
NOMINAL.update({name: [f.default for f in c.gains.fields] for name, c in controllers().items()
                if name not in NOMINAL})
# a controller with internal states takes (x, z) as one argument: the nominal x, z = 0
NOMINAL.update({f"xa_{name}": NOMINAL["x"] + [0.0] * len(c.states)
                for name, c in controllers().items() if c.states})
def _distinct_compilers(names):
    """The names that resolve to different programs (``cc`` is usually gcc: one build)."""
    seen, out = set(), []
    for c in names:
        path = shutil.which(c) if c else None
        if path and os.path.realpath(path) not in seen:
            seen.add(os.path.realpath(path))
            out.append(c)
    return out


COMPILERS = _distinct_compilers(["gcc", "clang", find_compiler()])
#: (compiler, optimisation) of each harness build: the strict flags' -O2, and GCC at -O3
#: (more vectorisation; GCC 12 -O2 had vectorised isfinite() into signalling compares)
BUILDS = [(c, "-O2") for c in COMPILERS] + [(c, "-O3") for c in COMPILERS if c == "gcc"]


def _cases():
    """(function, variant, what, args by kind, expected status) of every call."""
    out = []
    for fn in MANIFEST["functions"]:
        name = fn["name"].removeprefix("maglev_")
        args = fn["args"]
        for variant in ("double", "float"):
            def case(what, status, name=name, variant=variant, args=args, **changes):
                vals = {k: list(NOMINAL[k]) for k in args}
                for key, (i, v) in changes.items():
                    vals[key][i] = v
                out.append((name, variant, what, [vals[k] for k in args], status))

            case("nominal point", OK)
            xk = next((k for k in args if k == "x" or k.startswith("xa_")), None)
            if xk is not None:  # the plant's state (first in a controller's (x, z))
                case("x1 = 0 (sin x1 = 0: zero air gap)", SINGULAR, **{xk: (0, 0.0)})
                case("x1 = pi (sin x1 ~ 1e-16)", SINGULAR, **{xk: (0, math.pi)})
                case("x1 = NaN", NONFINITE, **{xk: (0, math.nan)})
                if name in LOW_GAIN_FUNCTIONS:
                    case("x3 = 0 (zero current, p = 0)", LOW_GAIN, **{xk: (2, 0.0)})
                    case("x3 = 1e-30 (p ~ 0)", LOW_GAIN, **{xk: (2, 1e-30)})
            if "F" in args:
                case("F1 = 0 (zero air gap)", SINGULAR, F=(0, 0.0))
                case("F3 = -1000 (negative radicand)", DOMAIN, F=(2, -1000.0))
            if "plant" in args:
                case("L = 1e-310 (subnormal)", PARAM, plant=(6, 1e-310))
                case("L = 0", PARAM, plant=(6, 0.0))
                big = 1e308 if variant == "double" else 1e38  # (float)1e308 is inf: status 1
                case(f"m = {big:g} (alpha2 = m g r / J overflows)", PARAM, plant=(3, big))
                case("l = 1e-160 (J l^2 underflows: alpha1 overflows)", PARAM,
                     plant=(2, 1e-160))
                # float only: J l^2 = 1e-40 is below FLT_MIN, a normal double
                case("J = 1e-30, l = 1e-5 (J l^2 subnormal in float)",
                     PARAM if variant == "float" else OK, plant=(1, 1e-30))
                out[-1][3][args.index("plant")][2] = 1e-5
            if "umax" in args:
                case("umax = NaN", PARAM, umax=(0, math.nan))
                case("umax = 0 (was: no limit)", PARAM, umax=(0, 0.0))
                case("umax = -1 (was: no limit)", PARAM, umax=(0, -1.0))
                case("umax = -inf", PARAM, umax=(0, -math.inf))
                case("umax = +inf (NO_LIMIT)", OK, umax=(0, math.inf))
            if "limits" in args:  # NaN or a zeroed limit must not fail open
                # a new field needs its contract written below
                assert set(LIMIT_INDEX) == {"gap_min", "p_min", "u_max", "i_min"}
                g, p, u, i = (LIMIT_INDEX[k] for k in ("gap_min", "p_min", "u_max", "i_min"))
                for field in ("gap_min", "p_min", "u_max"):
                    for v in (math.nan, 0.0, -1.0, -math.inf, 1e-310):
                        case(f"{field} = {v!r}", PARAM, limits=(LIMIT_INDEX[field], v))
                case("gap_min = +inf", PARAM, limits=(g, math.inf))
                case("p_min = +inf", PARAM, limits=(p, math.inf))
                case("u_max = +inf (NO_LIMIT)", OK, limits=(u, math.inf))
                case("gap_min = 0.5 > |sin 0.4|", SINGULAR, limits=(g, 0.5))
                case("p_min = 1e30 > |p|", LOW_GAIN, limits=(p, 1e30))
                # i_min: 0 (no bound) or a positive normal number of the precision
                for v in (math.nan, -1.0, -1e-30, -math.inf, math.inf):
                    case(f"i_min = {v!r}", PARAM, limits=(i, v))
                sub = 1e-310 if variant == "double" else 1e-40  # subnormal in the variant
                case(f"i_min = {sub!r} (subnormal)", PARAM, limits=(i, sub))
                case("i_min = 0 (no bound)", OK, limits=(i, 0.0))
                case("i_min = -0.0", OK, limits=(i, -0.0))
                case("i_min = 5 < |x3| = 5.46", OK, limits=(i, 5.0))
                case("i_min = 6 > |x3| = 5.46", LOW_GAIN, limits=(i, 6.0))
                case("i_min = 6 > |x3|, x3 = -5.46", LOW_GAIN, limits=(i, 6.0),
                     **{xk: (2, -5.46)})
                case("i_min = 6 > |x3| and gap_min = 0.5 > |sin 0.4|: the gap first",
                     SINGULAR, limits=(i, 6.0))
                out[-1][3][args.index("limits")][g] = 0.5
            if "nested" in args:
                case("K = 0", PARAM, nested=(0, 0.0))
    return out


def _lit(v: float, variant: str) -> str:
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "-INFINITY"
    if variant == "float":
        v = float(np.float32(v)) if abs(v) < 3.4e38 else v
        return f"(float){float(v).hex()}"
    return float(v).hex()


def _harness(cases) -> str:
    """One small function per case (built at -O0, a single main() of every call would
    need megabytes of stack), called in order by main()."""
    C = ["#include <errno.h>", "#include <fenv.h>", "#include <math.h>", "#include <stdio.h>",
         '#include "maglev.h"', '#include "maglev_f32.h"', "",
         f"#define NOUT {NOUT}", "static int untouched_d(const double *o)",
         "{ int i; for (i = 0; i < NOUT; ++i) { if (!(o[i] == -7777.0)) return 0; } return 1; }",
         "static int untouched_f(const float *o)",
         "{ int i; for (i = 0; i < NOUT; ++i) { if (!(o[i] == -7777.0f)) return 0; } return 1; }"]
    for k, (name, variant, _what, args, _) in enumerate(cases):
        T, pre, o, un = (("double", "maglev_", "od", "untouched_d") if variant == "double"
                         else ("float", "maglevf_", "of", "untouched_f"))
        decl = [f"  {T} a{j}[] = {{{', '.join(_lit(v, variant) for v in a)}}};"
                for j, a in enumerate(args)]
        call = ", ".join(f"a{j}" for j in range(len(args)))
        C += [f"static void case{k}(void)", "{", "  int s;", "  int fl;", "  int er;", "  int i;",
              f"  {T} {o}[NOUT];", *decl,
              f"  for (i = 0; i < NOUT; ++i) {{ {o}[i] = -7777.0{'f' if T == 'float' else ''}; }}",
              "  feclearexcept(FE_ALL_EXCEPT);", "  errno = 0;",
              f"  s = {pre}{name}({call}, {o});",
              "  fl = fetestexcept(FE_DIVBYZERO | FE_INVALID);", "  er = errno;",
              f'  printf("{name}|{variant}|%d|%d|%d|%d|%d\\n", {k}, s, fl != 0, er, {un}({o}));',
              "}"]
    C += ["int main(void)", "{",
          "  /* positive control: the harness sees a division by zero */",
          "  { volatile double z = 0.0; volatile double q; feclearexcept(FE_ALL_EXCEPT);",
          "    q = 1.0 / z; (void)q;",
          '    printf("control|double|1/0|0|%d|0|1\\n", fetestexcept(FE_DIVBYZERO) != 0); }',
          *(f"  case{k}();" for k in range(len(cases))),
          "  return 0;", "}", ""]
    return "\n".join(C)


@pytest.fixture(scope="module", params=BUILDS, ids=[" ".join(b) for b in BUILDS])
def results(request, tmp_path_factory):
    cc, opt = request.param
    d = tmp_path_factory.mktemp(f"contract_{cc}{opt}")
    cases = _cases()
    (d / "h.c").write_text(_harness(cases))
    # the library under test is built at `opt` with the library's strict flags (the -O2
    # objects are the compile cache's, shared with the warnings and simulator tests); the
    # harness (one main() of thousands of calls, which clang -O2 took 11 min to optimise)
    # at -O0, once per compiler: it only calls and records
    lib = [opt if f == "-O2" else f for f in STRICT_FLAGS] + [f"-I{GEN}"]
    harness = [f for f in STRICT_FLAGS if f not in ("-pedantic", "-O2")] + [
        "-O0", "-Wno-overflow", f"-I{GEN}"]
    objs = [compile_object(cc, d / "h.c", harness)]
    objs += [compile_object(cc, GEN / src, lib) for src in ("maglev.c", "maglev_f32.c")]
    exe = link(cc, objs, [], "h").path
    lines = subprocess.run([str(exe)], check=True, capture_output=True,
                           text=True).stdout.splitlines()
    control = lines[0].split("|")
    return f"{cc} {opt}", cases, control, [ln.split("|") for ln in lines[1:]]


def test_harness_sees_a_division_by_zero(results):
    """Positive control: without it, a harness that never saw a flag would pass."""
    _, _, control, _ = results
    assert control[4] == "1"


def test_rejected_inputs_return_their_status_without_fp_exception_or_errno(results):
    """Kills: sqrt before the domain check (FE_INVALID, errno = EDOM on glibc), division
    by sin^2 x1 or by p before the singular / low-gain checks (FE_DIVBYZERO), a validator
    that accepts subnormal parameters or overflowing derived constants (status 0 or 6
    instead of 2), umax NaN / <= 0 read as "no limit" (status 0 instead of 2), any
    output written on error (sentinel), and an ``all_finite`` written with ``isfinite()``
    (GCC -O2 / -O3 vectorise it for the 4-long (x, z) of nested_integral into packed
    ordered compares: FE_INVALID on x1 = NaN, 6 rows per GCC build)."""
    cc, cases, _, rows = results
    assert len(rows) == len(cases)
    bad = []
    for (name, variant, what, _, expect), row in zip(cases, rows):
        s, flag, err, untouched = (int(v) for v in row[3:])
        # flags are the contract on rejection only: on success clang's float build may
        # raise FE_INVALID in vector lanes it computes and discards (-fno-trapping-math)
        if s != expect or (s != OK and (untouched != 1 or flag or err)):
            bad.append(f"{variant} {name} [{what}]: status {s} (want {expect}), "
                       f"FE_DIVBYZERO|FE_INVALID raised {flag}, errno {err}, "
                       f"outputs untouched {untouched}")
    assert not bad, f"{cc}: " + "\n".join(bad)


def test_every_rejection_kind_is_exercised():
    """The case list reaches statuses 1 to 5 in both variants (not only the easy ones)."""
    got = {(v, s) for _, v, _, _, s in _cases()}
    for v in ("double", "float"):
        assert {(v, s) for s in (OK, NONFINITE, PARAM, SINGULAR, LOW_GAIN, DOMAIN)} <= got


@pytest.mark.parametrize("flag", ["-ffast-math", "-ffinite-math-only"])
@pytest.mark.parametrize("src", ["maglev.c", "maglev_f32.c", "maglev_sim.c"])
def test_fast_math_build_is_refused(flag, src):
    """Kills: building under fast-math, where isfinite() folds to 1 and x3 = NaN gave
    status 0 and u = NaN (a source without its `#error` guard). The refusal is the
    preprocessor's (`#error` on __FAST_MATH__ / __FINITE_MATH_ONLY__), so the preprocessor
    alone shows it; the control without the flag preprocesses."""
    base = [find_compiler(), "-std=c99", "-O2", f"-I{GEN}", "-E", str(GEN / src), "-o", os.devnull]
    subprocess.run(base, check=True, capture_output=True)
    bad = subprocess.run([*base, flag], capture_output=True, text=True)
    assert bad.returncode != 0
    assert "#error" in bad.stderr and "fast-math" in bad.stderr, bad.stderr[-500:]


@pytest.mark.parametrize("changes", [dict(m=1e308, g=1e10), dict(L=1e-310), dict(J=5e-324),
                                     dict(l=1e-160), dict(Ce=1e-300, J=1e10)])
def test_python_rejects_what_the_c_validator_rejects(changes):
    """The dataclass uses the same declarations as the C validator: denormal fields and
    derived constants (alpha1, alpha2) that overflow or underflow raise ValueError.
    Kills: a Python check that only tests > 0 (PlantParams(m=1e308, g=1e10) was
    accepted with alpha2 = inf)."""
    with pytest.raises(ValueError):
        PlantParams(**changes)


def test_python_accepts_the_paper_plant_and_a_large_but_finite_one():
    """Control: the constraints do not reject admissible values."""
    PlantParams()
    PlantParams(m=1e10, J=1e-3)
