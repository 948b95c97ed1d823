"""The generated C library: build hygiene, the bindings' errors, determinism of the generator.

Parity with the derivation is in test_parity.py, the status codes of every function of
every plant in test_status_codes.py, the SymPy vocabulary in test_vocabulary.py.
"""

from __future__ import annotations

import ctypes
import difflib
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from contract import LOW_GAIN, NONFINITE, NULL, PARAM, SINGULAR
from parity.base import base_args
from tolerances import P_MIN, SIN_MIN

from maglev_sym.codegen import render_all, write_files
from maglev_sym.codegen.function_spec import FunctionSpec
from maglev_sym.codegen.functions import function_specs
from maglev_sym.codegen.sympy_to_casadi import UndeclaredSymbolError, build_casadi_function, to_casadi
from maglev_sym.plants import get_plant
from maglev_sym.runtime.bindings import MaglevStatusError
from maglev_sym.runtime.build import compile_check

REPO = Path(__file__).resolve().parents[1]
GENERATED = REPO / "generated"
MANIFEST = json.loads((GENERATED / "manifest.json").read_text())
#: every generated C source and header (the double API maglev.c/.h and any variant)
C_SOURCES = sorted(GENERATED.glob("*.c"))
C_HEADERS = sorted(GENERATED.glob("*.h"))
#: the nested controller's valid point (its id 0 and name are a contract of the C API)
NESTED = base_args(get_plant(), ("x", "ref", "plant", "nested"))


def _status(lib, name, args):
    s, out = lib.call_status(name, *args, fill=-123456.789)
    if s != 0:
        assert np.all(out == -123456.789), f"{name} wrote {out} with status {s}"
    return s


def _with(args, i, j, value):
    new = [np.array(a, dtype=float) for a in args]
    new[i][j] = value
    return new


# =========================================================================== bindings
def test_status_precedence(lib):
    """Non-finite (1) before parameter (2) before gap (3) before low gain (4)."""
    x, ref, plant, g = NESTED
    bad_plant = plant.copy()
    bad_plant[0] = -1
    bad_gain = np.array([1.0, 1.0, 1.5, 1.0])
    gap = np.array([0.0, 0.0, 0.0])
    nan_ref = np.array([math.nan, 0, 0, 0])
    assert _status(lib, "nested", [gap, nan_ref, bad_plant, bad_gain]) == NONFINITE
    assert _status(lib, "nested", [gap, ref, bad_plant, g]) == PARAM
    assert _status(lib, "nested", [gap, ref, plant, bad_gain]) == PARAM
    assert _status(lib, "nested", [gap, ref, plant, g]) == SINGULAR
    assert _status(lib, "nested", [np.array([0.3, 0.0, 0.0]), ref, plant, g]) == LOW_GAIN


_dptr = ctypes.POINTER(ctypes.c_double)


def test_nested_null_argument_via_ctypes(lib):
    x, ref, plant, g = (np.ascontiguousarray(a) for a in NESTED)
    out = np.zeros(1)
    p = [a.ctypes.data_as(_dptr) for a in (x, ref, plant, g, out)]
    assert lib.raw.maglev_nested(p[0], None, p[2], p[3], p[4]) == NULL
    assert lib.raw.maglev_nested(None, p[1], p[2], p[3], p[4]) == NULL
    assert lib.raw.maglev_nested(p[0], p[1], p[2], p[3], None) == NULL


def test_call_raises_maglev_status_error(lib):
    x, ref, plant, g = NESTED
    with pytest.raises(MaglevStatusError) as info:
        lib.call("nested", _with(NESTED, 0, 2, 0.0)[0], ref, plant, g)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.status == LOW_GAIN and err.index is None and err.function == "maglev_nested"
    assert "status 4" in str(err) and "MAGLEV_ERR_LOW_GAIN" in str(err)
    with pytest.raises(ValueError, match="status 3"):
        lib.call("flat_map", [0.0, 0.0, 1.0], plant)
    np.testing.assert_array_equal(lib.call("nested", x, ref, plant, g),
                                  lib.call_status("nested", x, ref, plant, g)[1])


def test_batch_raises_with_the_index_of_the_first_failing_point(lib):
    x, ref, plant, g = NESTED
    xs = np.tile(x, (6, 1))
    xs[2, 2] = 0.0      # low gain (4)
    xs[4, 0] = math.pi  # zero air gap (3)
    with pytest.raises(MaglevStatusError) as info:
        lib.batch("nested", xs, ref, plant, g)
    err = info.value
    assert err.index == 2 and err.status == LOW_GAIN
    assert "at point 2" in str(err) and "maglev_nested_batch" in str(err)
    out, st = lib.batch("nested", xs, ref, plant, g, check=False)
    assert st.tolist() == [0, 0, 4, 0, 3, 0]
    assert np.isnan(out[[2, 4]]).all() and np.isfinite(out[[0, 1, 3, 5]]).all()
    xs[2, 2] = 2.0
    with pytest.raises(MaglevStatusError, match="at point 4"):
        lib.batch("nested", xs, ref, plant, g)


# =========================================================================== build hygiene
# (the generated sources' strict and extra warnings: tests/test_c_warnings.py)


def test_compile_check_detects_a_warning(tmp_path):
    """Negative control: the strict build really is strict (an unused variable fails)."""
    src = tmp_path / "bad.c"
    src.write_text("int f(void);\nint f(void)\n{\n  int unused;\n  return 0;\n}\n")
    res = compile_check([src], [tmp_path])
    assert res.returncode != 0 and "unused" in res.stderr


def test_header_compiles_as_cpp(tmp_path):
    """The header's extern "C" guard: it is usable from C++ (skipped without g++)."""
    import shutil

    cxx = shutil.which("g++") or shutil.which("clang++")
    if cxx is None:
        pytest.skip("no C++ compiler")
    src = tmp_path / "use.cpp"
    src.write_text('#include "maglev.h"\nint main() { double o[1]; '
                   "return maglev_nested(0, 0, 0, 0, o) == MAGLEV_ERR_NULL ? 0 : 1; }\n")
    res = subprocess.run([cxx, "-std=c++11", "-Wall", "-Wextra", "-Werror", "-fsyntax-only",
                          f"-I{GENERATED}", str(src)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def _strip_c_comments(text):
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return re.sub(r"//[^\n]*", " ", text)


FORBIDDEN = re.compile(r"\b(malloc|calloc|realloc|free|alloca|printf|fprintf|sprintf|"
                       r"snprintf|puts|fopen|FILE|stdio|stdlib|exit|abort)\b")


def _file_scope_mutable(text):
    """Lines at column 0 that declare a variable: no '(' (not a function), no 'const'."""
    bad = []
    for line in _strip_c_comments(text).splitlines():
        if not re.match(r"[A-Za-z_]", line) or line.startswith("#"):
            continue
        if "(" in line or re.search(r"\bconst\b", line):
            continue
        if re.match(r"(typedef|struct|enum|union)\b", line) and "=" not in line:
            continue
        if line.startswith('extern "C"'):
            continue
        bad.append(line)
    return bad


def test_file_scope_variable_regex_can_fail():
    snippet = ("static double state;\nint counter = 0;\nstatic const double k = 1.0;\n"
               "static int f(void)\n{\n  double local;\n}\n")
    assert _file_scope_mutable(snippet) == ["static double state;", "int counter = 0;"]
    assert FORBIDDEN.search("  p = malloc(8);") and not FORBIDDEN.search("  freeze = 1;")


def test_generated_c_has_no_heap_stdio_or_global_mutable_state():
    """grep generated/maglev.c (and every other generated .c/.h) for heap and stdio use
    and for file-scope variables that are not const."""
    assert GENERATED / "maglev.c" in C_SOURCES and GENERATED / "maglev.h" in C_HEADERS
    own_headers = {h.name for h in C_HEADERS}
    for src in C_SOURCES:
        code = _strip_c_comments(src.read_text())
        assert FORBIDDEN.search(code) is None, (src.name, FORBIDDEN.search(code))
        includes = re.findall(r"#include\s*[<\"]([^>\"]+)", code)
        # only the C standard's math.h, stddef.h (NULL), float.h (DBL_MIN...) and string.h
        # (memcpy: all_finite reads the bit pattern of a double / float), and the
        # generated headers
        # (and stdint.h: the firmware API's uint32_t sample count)
        std = {"math.h", "stddef.h", "float.h", "string.h", "stdint.h"}
        assert set(includes) <= std | own_headers, includes
        # every file that calls libm includes math.h (the CasADi ABI shim calls none)
        if re.search(r"\b(sin|cos|sqrt|fabs|isfinite)f?\(", code):
            assert "math.h" in includes, (src.name, includes)
    for path in C_SOURCES + C_HEADERS:
        assert _file_scope_mutable(path.read_text()) == [], path.name
    for h in C_HEADERS:
        header = _strip_c_comments(h.read_text())
        assert FORBIDDEN.search(header) is None, h.name
        # a header includes only generated headers (the simulator's includes the API's)
        # and math.h, for INFINITY (<PREFIX>NO_LIMIT, the stages' "no voltage limit"), and
        # stdint.h for the uint32_t tick count of the *_ticks entry points (stddef.h: the
        # firmware API's size_t context size)
        assert set(re.findall(r"#include\s*[<\"]([^>\"]+)", header)) <= own_headers | {
            "math.h", "stdint.h", "stddef.h"}, h.name


def test_header_declares_every_manifest_function_and_status_code():
    header = (GENERATED / "maglev.h").read_text()
    for f in MANIFEST["functions"]:
        args = ", ".join(f"const double *{i['name']}" for i in f["inputs"])
        assert f"int {f['name']}({args}, double *out);" in header
        assert (f"long {f['name']}_batch(long n, {args}, double *out, int *status);"
                in header)
    for name, v in MANIFEST["status_codes"].items():
        assert re.search(rf"#define {name} {v['value']} ", header)
    assert MANIFEST["thresholds"] == {"MAGLEV_SIN_MIN": SIN_MIN, "MAGLEV_P_MIN": P_MIN}
    # 0..7 from the API, 8 and 9 from the simulator, 10 from the firmware step: one table,
    # no gap in the codes
    assert [v["value"] for v in MANIFEST["status_codes"].values()] == list(range(11))


# =========================================================================== generator
def test_generator_refuses_an_undeclared_symbol():
    import casadi as ca

    x, zz = sp.symbols("x zz", real=True)
    with pytest.raises(UndeclaredSymbolError, match="zz") as info:
        to_casadi(x + zz * sp.sin(x), {x: ca.SX.sym("x")})
    assert isinstance(info.value, ValueError)
    # declared symbols are accepted
    X = ca.SX.sym("x")
    assert float(ca.Function("f", [X], [to_casadi(2 * sp.sin(x), {x: X})])(0.5)) == \
        pytest.approx(2 * math.sin(0.5), rel=1e-15)


def test_generator_refuses_a_spec_using_an_undeclared_input():
    """A function whose output uses u without declaring the input 'u' is refused."""
    from maglev_sym.paper.names import vector_field

    bad = FunctionSpec("bad", "x3' without u declared", ["x", "plant"],
                       [("x3dot", vector_field()[2])])
    with pytest.raises(UndeclaredSymbolError, match=r"\bu\b"):
        build_casadi_function(bad)
    with pytest.raises(UndeclaredSymbolError):
        render_all([bad])


def _diff(name, committed, fresh):
    return "".join(difflib.unified_diff(committed.splitlines(keepends=True),
                                        fresh.splitlines(keepends=True),
                                        f"generated/{name} (committed)", f"{name} (fresh)"))


@pytest.fixture(scope="module")
def rendered(specs):
    return render_all(list(specs.values()))


def test_codegen_is_deterministic_and_matches_committed_files(rendered):
    """render_all(function_specs()) is byte-identical twice (fresh derivation each time)
    and equal to generated/ (compare-or-update: run `make codegen` on mismatch)."""
    again = render_all(function_specs())
    assert again == rendered
    committed = {p.name: p.read_text(encoding="utf-8") for p in GENERATED.iterdir()
                 if p.is_file()}
    assert set(committed) == set(rendered), "generated/ has extra or missing files"
    stale = {n: _diff(n, committed[n], rendered[n]) for n in rendered
             if committed[n] != rendered[n]}
    assert not stale, "generated/ is stale; run `make codegen`:\n" + "\n".join(stale.values())


def test_codegen_is_independent_of_hash_seed(tmp_path):
    """A fresh process with another PYTHONHASHSEED writes byte-identical files."""
    env = dict(os.environ, PYTHONHASHSEED="12345")
    code = "import sys; from maglev_sym.codegen import generate; generate(sys.argv[1])"
    res = subprocess.run([sys.executable, "-c", code, str(tmp_path)], env=env,
                         capture_output=True, text=True, cwd=REPO)
    assert res.returncode == 0, res.stderr
    for p in GENERATED.iterdir():
        fresh = (tmp_path / p.name).read_bytes()
        assert fresh == p.read_bytes(), _diff(p.name, p.read_text(), fresh.decode())


def test_write_stage_writes_what_render_returns(tmp_path, rendered):
    paths = write_files(rendered, tmp_path / "out")
    assert sorted(p.name for p in paths) == sorted(rendered)
    for p in paths:
        assert p.read_bytes() == rendered[p.name].encode("utf-8")
        assert b"\r\n" not in p.read_bytes()


TIMESTAMP = re.compile(r"\b(19|20)\d\d[-/.]\d\d[-/.]\d\d\b|\b\d\d:\d\d(:\d\d)?\b|"
                       r"\b(Mon|Tue|Wed|Thu|Fri|Sat|Sun|Jan|Feb|Mar|Apr|May|Jun|Jul|Aug|Sep|"
                       r"Oct|Nov|Dec)\b|timestamp|generated (on|at)", re.I)


def test_every_generated_file_has_a_do_not_edit_banner_without_timestamp():
    names = sorted(p.name for p in GENERATED.iterdir() if p.is_file())
    assert {"CMakeLists.txt", "maglev.c", "maglev.h", "manifest.json"} <= set(names)
    for name in names:
        text = (GENERATED / name).read_text()
        if name.endswith(".json"):
            data = json.loads(text)
            assert data["generator"] == "maglev_sym.codegen"
            assert not TIMESTAMP.search(json.dumps({k: v for k, v in data.items()
                                                    if k != "functions"}))
            continue
        head = "\n".join(text.splitlines()[:5])
        first = text.splitlines()[0]
        assert "DO NOT EDIT" in first, f"{name}: first line {first!r}"
        assert first.startswith(("/*", "#"))
        assert "Generated by maglev_sym.codegen" in first
        assert not TIMESTAMP.search(head), f"{name}: {TIMESTAMP.search(head)} in banner"


def test_banner_hash_is_the_derivation_hash():
    """Each plant's C files carry the derivation hash of that plant's manifest."""
    seen = set()
    for man in sorted(GENERATED.glob("manifest*.json")):
        data = json.loads(man.read_text())
        h, stem = data["derivation_sha256"], data["prefix"][:-1]
        assert re.fullmatch(r"[0-9a-f]{64}", h)
        files = [p for p in C_SOURCES + C_HEADERS
                 if re.fullmatch(rf"{stem}(_f32|_sim|_casadi|_fw|_fw_f32)?\.[ch]", p.name)]
        # API, float API, simulator (.c/.h), CasADi ABI, firmware API (double, float)
        assert len(files) == 11, (man.name, files)
        for path in files:
            assert f"Derivation hash: {h}" in path.read_text(), path.name
        seen.update(files)
    assert seen == set(C_SOURCES + C_HEADERS)


