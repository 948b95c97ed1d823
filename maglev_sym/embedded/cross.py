"""Cross-compile the generated C for Cortex-M and measure it.

For each target (Cortex-M4F hard-float with the single-precision FPU, Cortex-M3
soft-float) and each variant (``maglev.c`` double, ``maglev_f32.c`` float):

* compile with the strict flags plus ``-Wdouble-promotion -Wfloat-conversion`` (one
  cached object per target, variant and level, :mod:`.compile_cache`; the PIL firmware
  links the same objects);
* list the undefined symbols (``arm-none-eabi-nm -u``): the float variant must
  call no double-precision helper (``__aeabi_d*``) and no double libm function;
* sizes: ``arm-none-eabi-size`` of the object and per-function sizes from
  ``arm-none-eabi-nm --size-sort -S`` (compiler clones such as ``.part.0`` and
  inlined static kernels are attributed to their public function);
* static stack from ``-fstack-usage`` / ``-fcallgraph-info=su``: the deepest
  call chain inside the object from each public function (library calls, i.e.
  libm and the soft-float helpers, are *not* included: the firmware measures
  the peak with them by stack painting, see :mod:`.pil`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from . import api
from .compile_cache import Built, compile_object
from .toolchain import EMBEDDED_DIR, FLOAT_STRICT, TARGETS, run, tool

__all__ = ["VARIANTS", "ObjectReport", "build_object", "cross_report", "DOUBLE_HELPERS",
           "DOUBLE_LIBM", "footprint", "footprint_function", "object_flags", "compile_variant"]

#: the two variants of the default plant's API (sources: :func:`.api.sources`)
VARIANTS = ("double", "float")
OPT_LEVELS = ["-O2", "-Os"]
DOUBLE_HELPERS = re.compile(r"^__aeabi_(d|l2d|ul2d|i2d|ui2d|f2d|d2)")
DOUBLE_LIBM = {"sin", "cos", "tan", "sqrt", "fabs", "fmin", "fmax", "pow", "exp", "log",
               "floor", "ceil", "atan2", "atan"}


@dataclass
class ObjectReport:
    target: str
    variant: str
    opt: str
    obj: Path
    undefined: list[str]
    text: int
    data: int
    bss: int
    function_sizes: dict[str, int]  # public function (and _batch) -> bytes of code
    helper_size: int  # shared static helpers (validation) not attributed to one function
    stack: dict[str, tuple[int, list[str]]]  # public function -> (bytes, library calls)
    frames: dict[str, int] = field(default_factory=dict)  # every .su entry

    @property
    def double_calls(self) -> list[str]:
        """Undefined symbols that are double-precision soft-float helpers or double libm."""
        return [s for s in self.undefined if DOUBLE_HELPERS.match(s) or s in DOUBLE_LIBM]


def _prefix(variant: str) -> str:
    m = api.manifest()
    return m["prefix"] if variant == "double" else m["float_prefix"]


def _public_of(sym: str, prefix: str, names: set[str]) -> str | None:
    base = sym.split(".")[0]
    for p in (prefix, f"{prefix}k_"):
        if base.startswith(p):
            rest = base[len(p):]
            if rest in names or (rest.endswith("_batch") and rest[:-6] in names):
                return rest
    return None


def _parse_ci(path: Path):
    nodes, edges = {}, {}
    for line in path.read_text().splitlines():
        m = re.match(r'node: \{ title: "([^"]+)" label: "([^"]*)"', line)
        if m:
            title, label = m.groups()
            sz = re.search(r"\\n(\d+) bytes \(([^)]*)\)", label)
            nodes[title] = int(sz.group(1)) if sz else None
            continue
        m = re.match(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', line)
        if m:
            edges.setdefault(m.group(1), set()).add(m.group(2))
    return nodes, edges


def _deepest(node, nodes, edges, memo, stack=()):
    """(bytes, external calls) of the deepest call chain from ``node`` (no recursion)."""
    if node in memo:
        return memo[node]
    if node in stack:
        raise RuntimeError(f"recursion through {node} in the generated code")
    own = nodes.get(node)
    if own is None:  # external (library) function
        return 0, {node.split(":")[-1]}
    best, ext = 0, set()
    for t in sorted(edges.get(node, ())):
        b, e = _deepest(t, nodes, edges, memo, stack + (node,))
        ext |= e
        best = max(best, b)
    memo[node] = (own + best, ext)
    return memo[node]


def object_flags(target: str, opt: str = "-O2") -> list[str]:
    """The flags of the generated API's Cortex-M objects (the PIL firmware links them too)."""
    return [*FLOAT_STRICT, opt, *TARGETS[target][0], "-ffunction-sections", "-fdata-sections",
            "-fstack-usage", "-fcallgraph-info=su"]


def compile_variant(target: str, variant: str, opt: str = "-O2",
                    source_dir: Path | None = None, std: str | None = None) -> Built:
    """The cached Cortex-M object of one variant (with its ``.su`` and ``.ci`` files);
    ``std`` replaces ``-std=c99`` (the contraction check builds ``-std=gnu99`` too)."""
    src = api.sources(source_dir)[variant]
    flags = object_flags(target, opt)
    if std is not None:
        flags = [f"-std={std}" if f.startswith("-std=") else f for f in flags]
    stem = f"{variant}_{target}_{opt.strip('-')}" + (f"_{std}" if std else "")
    return compile_object(tool("arm-none-eabi-gcc"), src, [*flags, f"-I{src.parent}"], stem)


def build_object(target: str, variant: str, out_dir: Path | None = None, opt: str = "-O2",
                 source_dir: Path | None = None) -> ObjectReport:
    """Compile one variant for one target (cached); raise on any warning.  ``out_dir`` is
    not used any more (the object lives in the compile cache)."""
    nm, size = tool("arm-none-eabi-nm"), tool("arm-none-eabi-size")
    prefix = _prefix(variant)
    names = set(api.function_names(source_dir))
    obj = compile_variant(target, variant, opt, source_dir).path
    undefined = sorted(ln.split()[-1] for ln in run([nm, "-u", obj]).stdout.splitlines()
                       if ln.strip())
    sz = run([size, obj]).stdout.splitlines()[1].split()
    text, data, bss = int(sz[0]), int(sz[1]), int(sz[2])
    fsizes: dict[str, int] = {}
    helper = 0
    for ln in run([nm, "--size-sort", "-S", obj]).stdout.splitlines():
        parts = ln.split()
        if len(parts) != 4 or parts[2].lower() not in ("t", "r", "d", "b"):
            continue
        nbytes, sym = int(parts[1], 16), parts[3]
        pub = _public_of(sym, prefix, names)
        if pub is None:
            helper += nbytes
        else:
            fsizes[pub] = fsizes.get(pub, 0) + nbytes
    frames = {}
    su = obj.with_suffix(".su")
    for ln in su.read_text().splitlines():
        loc, nbytes, _kind = ln.rsplit("\t", 2)
        frames[loc.rsplit(":", 1)[-1]] = int(nbytes)
    nodes, edges = _parse_ci(obj.with_suffix(".ci"))
    memo: dict = {}
    stack = {}
    for title in nodes:
        name = title.rsplit(":", 1)[-1]
        if nodes[title] is not None and "." not in name and _public_of(name, prefix, names) \
                and name.startswith(prefix):
            b, ext = _deepest(title, nodes, edges, memo)
            stack[name[len(prefix):]] = (b, sorted(ext))
    return ObjectReport(target, variant, opt, obj, undefined, text, data, bss, fsizes, helper,
                        stack, frames)


def cross_report(out_dir: Path, source_dir: Path | None = None) -> list[ObjectReport]:
    """Every target x variant x optimization level."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return [build_object(t, v, out_dir, o, source_dir)
            for t in TARGETS for v in VARIANTS for o in OPT_LEVELS]


def footprint_function(source_dir: Path | None = None) -> str:
    """The function whose footprint is measured: the first registered controller's law."""
    return api.manifest(source_dir)["controllers"][0]["name"]


def footprint(target: str, out_dir: Path, opt: str = "-Os",
              source_dir: Path | None = None) -> dict:
    """Flash (text + data) and RAM (data + bss) added by one call of
    :func:`footprint_function` (the nested controller), libm and soft-float helpers
    included: a minimal firmware with the call minus the same firmware without it
    (``--gc-sections``)."""
    gcc, size = tool("arm-none-eabi-gcc"), tool("arm-none-eabi-size")
    srcs = api.sources(source_dir)
    g = srcs["double"].parent
    fn = footprint_function(source_dir)
    tflags = TARGETS[target][0]
    res = {}
    for which in ("NONE", "FLOAT", "DOUBLE"):
        elf = out_dir / f"footprint_{target}_{which.lower()}{opt}.elf"
        run([gcc, *FLOAT_STRICT, opt, *tflags, "-ffunction-sections", "-fdata-sections",
             f"-DMAGLEV_FOOTPRINT_{which}", f"-DFOOTPRINT_FN=HN_{fn}", f"-I{g}",
             f"-I{EMBEDDED_DIR}", "-nostartfiles", "-T",
             EMBEDDED_DIR / "mps2.ld", "-Wl,--gc-sections", "--specs=nano.specs",
             "--specs=nosys.specs", EMBEDDED_DIR / "footprint_main.c", EMBEDDED_DIR / "startup.c",
             EMBEDDED_DIR / "semihost.c", srcs["double"], srcs["float"], "-lm", "-o", elf])
        t, d, b = (int(v) for v in run([size, elf]).stdout.splitlines()[1].split()[:3])
        res[which.lower()] = (t, d, b)
    base = res["none"]
    return {v: {"flash": res[v][0] + res[v][1] - base[0] - base[1],
                "ram": res[v][1] + res[v][2] - base[1] - base[2]} for v in ("float", "double")}
