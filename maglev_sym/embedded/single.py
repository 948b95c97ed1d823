"""Proof that ``maglev_f32.c`` is single precision all the way through.

* lexical: no ``double`` token, every floating literal has an ``f`` suffix, every libm
  call is the ``f`` form (``sinf``, ``cosf``, ``sqrtf``, ``fabsf``, ``fminf``, ``fmaxf``);
* compilers: host gcc and clang with ``-std=c99 -pedantic -Wall -Wextra -Werror
  -Wdouble-promotion -Wfloat-conversion`` (and ``-Wconversion``), and
  arm-none-eabi-gcc for both Cortex-M targets (:mod:`.cross`);
* object code: for the Cortex-M4F (single-precision FPU) the float object calls no
  double-precision soft-float helper (``__aeabi_d*``) and no double libm function
  (:attr:`.cross.ObjectReport.double_calls`);
* contraction: ISO ``-std=c99`` disables floating-point contraction (GCC's
  ``-ffp-contract=off`` in ISO modes); the report counts the fused multiply-adds that
  GNU mode (``-std=gnu99``, CMake's default for ``C_STANDARD 99``) would emit.
"""

from __future__ import annotations

import re
import shutil
from dataclasses import dataclass
from pathlib import Path

from . import api
from .compile_cache import CompileError, compile_object
from .cross import compile_variant
from .toolchain import FLOAT_STRICT, run, tool

__all__ = ["lexical_float_check", "host_compile_checks", "fma_count", "LexicalResult"]

_LIBM = r"\b(sin|cos|tan|sqrt|fabs|fmin|fmax|pow|exp|log|floor|ceil|atan2?|hypot)\s*\("
_FLOAT_LIT = re.compile(
    r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)([fFlL]?)(?![\w.])")


@dataclass
class LexicalResult:
    literals: int
    unsuffixed: list[str]
    double_tokens: int
    double_libm: list[str]
    float_libm: dict

    @property
    def passed(self) -> bool:
        return not self.unsuffixed and self.double_tokens == 0 and not self.double_libm


def _strip(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    return re.sub(r'"(?:\\.|[^"\\])*"', '""', text)


def lexical_float_check(path: Path | None = None) -> LexicalResult:
    """Scan ``maglev_f32.c`` (comments and strings removed)."""
    p = Path(path or api.sources()["float"])
    code = _strip(p.read_text())
    lits = _FLOAT_LIT.findall(code)
    unsuffixed = [a + b for a, b in lits if b not in ("f", "F")]
    dbl = len(re.findall(r"\bdouble\b", code))
    dlibm = [m.group(1) for m in re.finditer(_LIBM, code)]
    flibm: dict = {}
    for m in re.finditer(r"\b(sinf|cosf|tanf|sqrtf|fabsf|fminf|fmaxf|powf|expf|logf)\s*\(", code):
        flibm[m.group(1)] = flibm.get(m.group(1), 0) + 1
    return LexicalResult(len(lits), unsuffixed, dbl, dlibm, flibm)


def host_compile_checks(source_dir: Path | None = None) -> dict:
    """``{compiler: (ok, stderr)}`` for the float variant with the strict float flags: an
    -O2 object (cached; the PIL host twin links it) and, with ``-Wconversion`` added, a
    syntax-only pass (``-Wconversion`` is a front-end warning, the -O2 build above has
    every warning that needs the optimiser)."""
    src = api.sources(source_dir)["float"]
    g = src.parent
    res = {}
    for cc in ("gcc", "clang"):
        exe = shutil.which(cc)
        if exe is None:
            continue
        try:
            built = compile_object(exe, src, [*FLOAT_STRICT, "-O2", f"-I{g}"])
            res[cc] = (built.stderr == "", built.stderr)
        except CompileError as exc:
            res[cc] = (False, str(exc))
        p = run([exe, *FLOAT_STRICT, "-Wconversion", "-fsyntax-only", f"-I{g}", src],
                check=False)
        res[f"{cc} -Wconversion"] = (p.returncode == 0 and p.stderr == "", p.stderr)
    return res


def fma_count(std: str, source_dir: Path | None = None, out: Path | None = None) -> int:
    """Fused multiply-add instructions in the Cortex-M4F float object built with ``-std=std``
    (the cross object of :mod:`.cross`, ``-std`` replaced; ``out`` is not used any more)."""
    obj = compile_variant("cortex-m4f", "float", "-O2", source_dir,
                          None if std == "c99" else std).path
    dis = run([tool("arm-none-eabi-objdump"), "-d", obj]).stdout
    return len(re.findall(r"\bv(fma|fms|fnma|fnms)\.f32\b", dis))
