"""The C API reference of the documentation site, rendered from the generated headers
(``generated/maglev.h``, ``generated/maglev_sim.h``, ``generated/CMakeLists.txt``), so
that it always matches the committed C.  Robust to the headers' growth: whatever is not
recognised is still in the verbatim header at the end of the page.
"""

from __future__ import annotations

import re
from pathlib import Path

from site_pages import ROOT, code, table

_DEFINE = re.compile(r"^#define\s+(\w+)\s+(.+?)\s*(?:/\*\s*(.*?)\s*\*/)?\s*$")
_LIMIT = r"MAGLEV_\w+_(MIN|MAX)"


def _header_functions(text: str) -> list[tuple[str, str, list[str]]]:
    """(name, comment, prototypes) of each documented function declaration."""
    out = []
    for m in re.finditer(r"/\*((?:(?!\*/).)*?)\*/\s*\n((?:(?:int|long|void|float|double)\s"
                         r"[^;{#]*?\([^;{]*?\)\s*;\s*\n?)+)", text, re.S):
        comment = "\n".join(ln.strip().lstrip("*").strip() for ln in m.group(1).splitlines())
        protos = [" ".join(p.split()) + ";" for p in m.group(2).split(";") if p.strip()]
        name = re.search(r"(\w+)\s*\(", protos[0]).group(1)
        out.append((name, comment.strip(), protos))
    return out


def _defines(text: str) -> dict[str, tuple[str, str]]:
    """``#define NAME value /* comment */`` of a header: NAME -> (value, comment)."""
    out = {}
    for line in text.splitlines():
        m = _DEFINE.match(line)
        if m:
            out[m.group(1)] = (m.group(2), m.group(3) or "")
    return out


def _comment_block(match: re.Match | None) -> str:
    if match is None:
        return ""
    return code("text", "\n".join(ln.strip().lstrip("*").rstrip()
                                  for ln in match.group(1).splitlines()))


def _macro_sections(text: str, defines: dict[str, tuple[str, str]]) -> list[str]:
    """What the header promises, the vector lengths, the status codes, the thresholds."""
    out = []
    intro = re.search(r"/\*\s*(C API.*?)\*/", text, re.S)
    if intro:
        out.append("## What the header promises\n\n" + _comment_block(intro))
    sizes = [[f"`{k}`", v] for k, (v, _) in defines.items()
             if re.fullmatch(r"MAGLEV_N[A-Z_]+|MAGLEV_MAX_\w+", k)]
    if sizes:
        out.append("## Vector lengths\n\n" + table(["macro", "value"], sizes))
    status = [[f"`{k}`", v, c] for k, (v, c) in defines.items()
              if re.fullmatch(r"MAGLEV_(OK|ERR_\w+|SIM_\w+)", k)]
    if status:
        out.append("## Status codes\n\nEvery function returns one of these; on a nonzero "
                   "status nothing is written to `out`. The simulator's stop reasons use "
                   "the same table.\n\n" + table(["code", "value", "meaning"], status))
    thresholds = [[f"`{k}`", v, c] for k, (v, c) in defines.items()
                  if re.fullmatch(_LIMIT, k) and not k.startswith("MAGLEV_MAX_")]
    if thresholds:
        out.append("## Thresholds of the singular set\n\n"
                   + table(["macro", "value", "meaning"], thresholds))
    return out


def _xmacro_section(text: str) -> list[str]:
    xm = re.search(r"((?s:/\* Every public function.*?\*/)\s*\n)?((?:#define MAGLEV_\w+ \d+\n)*"
                   r"#define MAGLEV_FOR_EACH_FUNCTION\(X\)(?:.*\\\n)*.*\n)", text)
    if not xm:
        return []
    return ["## The X-macro\n\n`MAGLEV_FOR_EACH_FUNCTION(X)` lists every public function "
            "with its argument kinds, so that harnesses, bindings and tests can be "
            "written once for all functions (the fuzz, sanitizer and footprint "
            "harnesses are built this way):\n\n"
            + code("c", (xm.group(1) or "") + xm.group(2))
            + "\nFor example, a table of the output lengths of all functions:\n\n"
            + code("c", "#define OUT_LEN(name, n_args, n_out, ...) n_out,\n"
                   "static const int out_len[MAGLEV_NFUNCTIONS] = {\n"
                   "    MAGLEV_FOR_EACH_FUNCTION(OUT_LEN)\n};")]


def _kind_sections(defines: dict[str, tuple[str, str]]) -> list[str]:
    """The argument kinds with their defaults, and every macro not shown elsewhere."""
    out, rows = [], []
    for k in [k[len("MAGLEV_LEN_"):] for k in defines if k.startswith("MAGLEV_LEN_")]:
        if k == "none":
            continue
        length = defines.get(f"MAGLEV_LEN_{k}", ("", ""))[0]
        default = defines.get(f"MAGLEV_DEFAULT_{k}", ("", ""))[0]
        rows.append([f"`{k}`", f"`{length}`", f"`{default}`" if default else ""])
    if rows:
        out.append("## Argument kinds and default initializers\n\n`MAGLEV_LEN_<kind>` is the "
                   "length of an argument kind and `MAGLEV_DEFAULT_<kind>` a nominal "
                   "admissible value of it, usable as an initializer "
                   "(`double plant[MAGLEV_NPLANT] = MAGLEV_DEFAULT_plant;`).\n\n"
                   + table(["kind", "length", "default initializer"], rows))
    other = [[f"`{k}`", f"`{v}`", c] for k, (v, c) in defines.items()
             if not re.match(r"MAGLEV_(N[A-Z_]+|MAX_\w+|OK|ERR_\w+|SIM_\w+|LEN_\w+|DEFAULT_\w+|"
                             r"FOR_EACH_FUNCTION|H)$", k) and not re.fullmatch(_LIMIT, k)]
    if other:
        out.append("## Other macros\n\n" + table(["macro", "value", "comment"], other))
    return out


def _function_blocks(text: str, lead: str = "") -> list[str]:
    return [f"{lead}### `{name}`\n\n" + code("text", comment) + "\n" + code("c", "\n".join(protos))
            for name, comment, protos in _header_functions(text)]


def _simulator_section(gen: Path) -> list[str]:
    sim = gen / "maglev_sim.h"
    if not sim.is_file():
        return []
    stext = sim.read_text(encoding="utf-8")
    block = ["## The simulator (`generated/maglev_sim.h`)\n"]
    intro = re.search(r"/\*\s*(Closed-loop simulator.*?)\*/", stext, re.S)
    if intro:
        block.append(_comment_block(intro))
    ids = [[f"`{m.group(1)}`", m.group(2), m.group(3) or ""]
           for m in map(_DEFINE.match, stext.splitlines()) if m]
    if ids:
        block.append("\n" + table(["macro", "value", "comment"], ids))
    block += _function_blocks(stext, lead="\n")
    return ["\n".join(block)]


def _packaging_sections(gen: Path) -> list[str]:
    """The other generated headers, and the CMake project for a firmware."""
    out = []
    others = sorted(p.name for p in gen.glob("*.h") if p.name not in ("maglev.h", "maglev_sim.h"))
    if others:
        out.append("## The other headers\n\n" + ", ".join(f"`generated/{n}`" for n in others)
                   + " are generated by the same code generator: `*_f32.h` is the same API in "
                   "true single precision (`float` literals, `sinf`, ...), and every further "
                   "plant (`ball.h`: the levitated ball) has its own prefix.\n")
    cmake = gen / "CMakeLists.txt"
    if cmake.is_file():
        out.append("## Firmware: CMake\n\n`generated/CMakeLists.txt` builds the generated C as "
                   "static libraries for a firmware project (see the "
                   "[embedded checks](embedded.md) for the cross-compiled sizes and the "
                   "processor-in-the-loop runs):\n\n"
                   + code("cmake", cmake.read_text(encoding="utf-8"))
                   + "\nIn the firmware's own `CMakeLists.txt`:\n\n"
                   + code("cmake", "add_subdirectory(path/to/generated maglev)\n"
                          "target_link_libraries(firmware PRIVATE maglev_f32)   # or maglev"))
    return out


def c_api_markdown() -> str:
    """The C API reference, rendered from the generated headers."""
    gen = ROOT / "generated"
    header = gen / "maglev.h"
    if not header.is_file():
        return ('!!! warning "No generated header"\n    `generated/maglev.h` is missing: '
                "run `make codegen`.\n")
    text = header.read_text(encoding="utf-8")
    defines = _defines(text)
    out = _macro_sections(text, defines) + _xmacro_section(text) + _kind_sections(defines)
    functions = _function_blocks(text)
    if functions:
        out.append("## Functions\n")
        out += functions
    out += _simulator_section(gen) + _packaging_sections(gen)
    out.append("## The whole header\n\n??? abstract \"generated/maglev.h\"\n\n"
               + "".join("    " + ln + "\n" for ln in code("c", text).splitlines()))
    return "\n\n".join(out) + "\n"
