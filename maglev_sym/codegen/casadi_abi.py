"""Render CasADi's external-function ABI for the generated C library.

``casadi.external(name, path)`` loads a function from a shared library by looking up
a fixed set of symbols (CasADi >= 3.6; the names below are the ones CasADi's own
code generator emits, checked against the installed ``casadi.__version__`` by
``tests/test_interop.py``)::

    int        NAME(const casadi_real **arg, casadi_real **res,
                    casadi_int *iw, casadi_real *w, int mem);   /* 0: success */
    casadi_int NAME_n_in(void);
    casadi_int NAME_n_out(void);
    const char *NAME_name_in(casadi_int i);
    const char *NAME_name_out(casadi_int i);
    const casadi_int *NAME_sparsity_in(casadi_int i);   /* compressed column storage */
    const casadi_int *NAME_sparsity_out(casadi_int i);
    int        NAME_work(casadi_int *sz_arg, casadi_int *sz_res,
                         casadi_int *sz_iw, casadi_int *sz_w);

``casadi_real`` is ``double`` and ``casadi_int`` is ``long long int`` unless the
including build defines them (CasADi's defaults; the generated file refuses, at
compile time, a ``casadi_real`` that is not the size of ``double``).

The eval symbol ``NAME`` cannot be the checked function's own name
(``maglev_nested`` already has the C API's signature), so each public function
``<prefix><name>`` gets the CasADi name ``<prefix>casadi_<name>``
(:func:`casadi_name`): ``casadi.external("maglev_casadi_nested", path)``.
Inputs are dense column vectors named as in the C API (``x``, ``ref``, ``plant``,
``gains``...); there is one scalar output per declared output (``u``; ``xdot1``,
``xdot2``, ``xdot3``...), the signature of
:func:`maglev_sym.runtime.interop.casadi_function` with ``split=True`` (its default
layout is one column output).

Each ``NAME`` calls the checked function and returns its status: a nonzero status
(singular state, invalid parameters...) makes CasADi report that the evaluation
failed, and nothing is written to ``res``.  A NULL ``arg[i]`` is an all-zero input
(CasADi's convention); a NULL ``res[j]`` is an output that is not wanted.  No heap,
no stdio, no mutable globals: the only file-scope data are ``const`` sparsity
patterns and a ``const`` zero vector.
"""

from __future__ import annotations

from ..plants import default_plant, get_plant
from .banner import BANNER, GENERATOR, derivation_hash
from .function_spec import FunctionSpec
from .functions import function_specs

__all__ = ["casadi_name", "casadi_abi_file", "render_casadi_abi", "CASADI_INT", "CASADI_REAL"]

#: CasADi's default ``casadi_int`` (its code generator's ``#define casadi_int``)
CASADI_INT = "long long int"
#: CasADi's default ``casadi_real``
CASADI_REAL = "double"


def casadi_name(name: str, plant=None) -> str:
    """The CasADi external name of public function ``name`` (``nested`` -> ``maglev_casadi_nested``).

    Parameters
    ----------
    name : str
        Function name without the plant prefix (``"nested"``, ``"plant_rhs"``...).
    plant : Plant or str, optional
        The plant (default: the beam balance).

    Returns
    -------
    str
    """
    return f"{get_plant(plant).prefix}casadi_{name}"


def casadi_abi_file(plant=None) -> str:
    """File name of the rendered ABI source of ``plant`` (``maglev_casadi.c``)."""
    return f"{get_plant(plant).file_stem}_casadi.c"


def _sparsity_name(h: str, n: int) -> str:
    return f"{h}sp_dense_{n}"


def _switch(values: list[str], default: str) -> list[str]:
    L = ["  switch (i) {"]
    L += [f"    case {i}: return {v};" for i, v in enumerate(values)]
    L += [f"    default: return {default};", "  }"]
    return L


def _render_function(spec: FunctionSpec, plant, h: str) -> list[str]:
    cname = casadi_name(spec.name, plant)
    api = f"{plant.prefix}{spec.name}"
    kinds = spec.arg_kinds()
    n_in, n_out = len(kinds), spec.n_out
    ok = f"{plant.macro_prefix}OK"
    args = ",\n      ".join(f"(arg[{i}] != NULL) ? arg[{i}] : {h}zeros" for i in range(n_in))
    L = [f"/* {cname}: CasADi ABI of {api} -- {spec.doc} */",
         f"int {cname}(const casadi_real **arg, casadi_real **res, casadi_int *iw,",
         "    casadi_real *w, int mem)",
         "{",
         f"  double out[{n_out}];",
         "  int status;",
         "  (void)iw;",
         "  (void)w;",
         "  (void)mem;",
         f"  status = {api}(",
         f"      {args},",
         "      out);",
         f"  if (status == {ok}) {{"]
    for j in range(n_out):
        L += [f"    if (res[{j}] != NULL) {{", f"      res[{j}][0] = out[{j}];", "    }"]
    L += ["  }", "  return status;", "}", ""]
    L += [f"casadi_int {cname}_n_in(void)", "{", f"  return {n_in};", "}", "",
          f"casadi_int {cname}_n_out(void)", "{", f"  return {n_out};", "}", ""]
    L += [f"const char *{cname}_name_in(casadi_int i)", "{"]
    L += _switch([f'"{k.name}"' for k in kinds], "NULL") + ["}", ""]
    L += [f"const char *{cname}_name_out(casadi_int i)", "{"]
    L += _switch([f'"{n}"' for n, _ in spec.outputs], "NULL") + ["}", ""]
    L += [f"const casadi_int *{cname}_sparsity_in(casadi_int i)", "{"]
    L += _switch([_sparsity_name(h, len(k)) for k in kinds], "NULL") + ["}", ""]
    L += [f"const casadi_int *{cname}_sparsity_out(casadi_int i)", "{",
          f"  return (i >= 0 && i < {n_out}) ? {_sparsity_name(h, 1)} : NULL;", "}", ""]
    L += [f"int {cname}_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,",
          "    casadi_int *sz_w)", "{",
          f"  if (sz_arg != NULL) {{\n    *sz_arg = {n_in};\n  }}",
          f"  if (sz_res != NULL) {{\n    *sz_res = {n_out};\n  }}",
          "  if (sz_iw != NULL) {\n    *sz_iw = 0;\n  }",
          "  if (sz_w != NULL) {\n    *sz_w = 0;\n  }",
          "  return 0;", "}", ""]
    return L


def _prototypes(spec: FunctionSpec, plant) -> list[str]:
    c = casadi_name(spec.name, plant)
    return [f"int {c}(const casadi_real **arg, casadi_real **res, casadi_int *iw,",
            "    casadi_real *w, int mem);",
            f"casadi_int {c}_n_in(void);",
            f"casadi_int {c}_n_out(void);",
            f"const char *{c}_name_in(casadi_int i);",
            f"const char *{c}_name_out(casadi_int i);",
            f"const casadi_int *{c}_sparsity_in(casadi_int i);",
            f"const casadi_int *{c}_sparsity_out(casadi_int i);",
            f"int {c}_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,",
            "    casadi_int *sz_w);"]


def render_casadi_abi(plant=None, specs: list[FunctionSpec] | None = None,
                      dhash: str | None = None) -> dict[str, str]:
    """``{<stem>_casadi.c: text}``: CasADi's external-function ABI of every public function.

    Parameters
    ----------
    plant : Plant, optional
        The plant (default: the beam balance).
    specs : list of FunctionSpec, optional
        The functions to wrap (default: ``function_specs(plant)``).
    dhash : str, optional
        Derivation hash for the banner (default: computed from ``specs``).

    Returns
    -------
    dict of str to str
        One C99 file, to be compiled into the same library as ``<stem>.c``.
    """
    plant = plant or default_plant()
    specs = list(specs if specs is not None else function_specs(plant))
    dhash = dhash or derivation_hash(specs)
    h = f"{plant.prefix}casadi_"  # helpers of this translation unit
    lengths = sorted({len(k) for s in specs for k in s.arg_kinds()} | {1})
    L = [BANNER.format(gen=GENERATOR, h=dhash).rstrip("\n"),
         "",
         f"/* CasADi external-function ABI of the {plant.prefix} API: for every public function",
         f" * {plant.prefix}NAME, casadi.external(\"{plant.prefix}casadi_NAME\", <library>) loads a",
         " * casadi.Function with the C API's inputs (dense columns, same names) and one scalar",
         " * output per declared output. Each call returns the checked function's status: nonzero",
         " * (see the status codes of the header) makes CasADi report a failed evaluation, and",
         " * nothing is written to res. A NULL arg[i] is an all-zero input; a NULL res[j] is",
         " * skipped. No heap, no stdio, no mutable globals. Compile into the same library as",
         f" * {plant.file_stem}.c. */",
         "",
         "#include <stddef.h>",
         f'#include "{plant.file_stem}.h"',
         "",
         "#ifndef casadi_real",
         f"#define casadi_real {CASADI_REAL}",
         "#endif",
         "#ifndef casadi_int",
         f"#define casadi_int {CASADI_INT}",
         "#endif",
         "",
         "/* the wrapped API is double precision: refuse any other casadi_real at compile time */",
         f"typedef char {h}real_is_double[(sizeof(casadi_real) == sizeof(double)) ? 1 : -1];",
         "",
         "/* ---- exported symbols (looked up by name by casadi.external) ---- */"]
    for s in specs:
        L += _prototypes(s, plant)
    L += ["",
          "/* ---- constant data: an all-zero input, and dense n x 1 sparsity patterns",
          " * {nrow, ncol, colind[0..ncol], row[0..nnz-1]} ---- */",
          f"static const double {h}zeros[{max(lengths)}] = {{0.0}};"]
    for n in lengths:
        vals = [n, 1, 0, n] + list(range(n))
        L.append(f"static const casadi_int {_sparsity_name(h, n)}[{len(vals)}] = "
                 f"{{{', '.join(map(str, vals))}}};")
    L.append("")
    for s in specs:
        L += _render_function(s, plant, h)
    return {casadi_abi_file(plant): "\n".join(L)}
