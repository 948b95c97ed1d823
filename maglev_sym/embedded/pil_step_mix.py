"""The dynamic instruction mix of the firmware step and a cycle estimate from it
(:mod:`.pil_step`, docs/EMBEDDED.md section 4b).

QEMU counts instructions, not cycles.  ``pil_step_mix.c`` runs, per case, a typical step
(the second sample at the sine scenario's start) and the grid's worst accepted state
under QEMU's instruction trace (``-d exec,nochain`` with one instruction per translation
block: every executed instruction's address).  Each step is found by the address of its
``<pf><controller>_step``; its instructions are classified from the firmware's
disassembly and weighted with the Cortex-M4 timings of the Technical Reference Manual
(r0p1, tables 3-1 and 7-1), as a lower and an upper bound:

* data processing, multiply (and multiply-accumulate), IT: 1 (IT: 0 when folded, lower);
  ``sdiv``/``udiv``: 2 to 12;
* ``ldr``/``str`` and their byte, half and signed forms: 2, 1 when it follows another
  load or store (pipelined, lower); ``ldrd``/``strd``: 3; ``ldm``/``stm``/``push``/``pop``:
  1 + N (N registers);
* a branch: 1 not taken, 1 + P taken (``pop {pc}``, ``bx``, ``bl``...: + P), P = 1 (lower)
  to 3 (upper), the pipeline refill;
* FPU: ``vadd``, ``vsub``, ``vmul``, ``vneg``, ``vabs``, ``vcmp``, ``vcvt``, ``vmov``,
  ``vmrs``: 1 (``vmov`` of two core registers: 2); ``vmla``/``vfma`` family: 3;
  ``vdiv``, ``vsqrt``: 14; ``vldr``/``vstr``: 2; ``vldm``/``vstm``/``vpush``/``vpop``: 1 + N
  (N words);

with zero-wait-state memory (no flash wait states, no cache misses).  The worst step's
count is the timing build's grid maximum minus its call (a cross-check of the two
counters: tests/test_embedded_pil_step.py).
"""

from __future__ import annotations

import re
from pathlib import Path

from ..files.atomic_io import atomic_write_text
from .compile_cache import compile_object, link
from .cross import object_flags
from .pil import FW_FLAGS, run_qemu
from .pil_step_cases import generated_sources
from .toolchain import EMBEDDED_DIR, RUN_LIMIT, TARGETS, run, tool

__all__ = ["P_REFILL", "classify", "cycles", "build_mix", "run_mix"]

#: pipeline refill of a taken branch, cycles (lower, upper)
P_REFILL = (1, 3)
_BRANCH = re.compile(r"(b|bl|bx|blx)(eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)?"
                     r"(\.w|\.n)?")
_TRACE = re.compile(r"^Trace \d+: 0x[0-9a-f]+ \[[0-9a-f]+/([0-9a-f]+)/")


def _nregs(ops: str) -> int:
    """Registers (32-bit words) in a register list ``{r4, r5, lr}``, ``{d8-d12}``."""
    m = re.search(r"\{(.*)\}", ops)
    if not m:
        return 1
    n = 0
    for part in m.group(1).split(","):
        part = part.strip()
        r = re.fullmatch(r"([rsd])(\d+)-[rsd](\d+)", part)
        words = 2 if part.startswith("d") else 1
        n += words * ((int(r.group(3)) - int(r.group(2)) + 1) if r else 1)
    return n


def classify(mnemonic: str, ops: str) -> str:
    """The timing class of one instruction (the module docstring's list)."""
    m = mnemonic.lower().split(".")[0]
    if m.startswith("v"):
        if m in ("vdiv", "vsqrt"):
            return "fp_div"
        if m[1:4] in ("mla", "mls", "fma", "fms") or m[1:5] in ("nmla", "nmls", "fnma", "fnms"):
            return "fp_mac"
        if m in ("vldr", "vstr"):
            return "fp_mem"
        if m in ("vldm", "vstm", "vpush", "vpop") or m.startswith(("vldm", "vstm")):
            return "fp_multi"
        if m == "vmov" and ops.count("r") >= 2 and re.search(r"\br\d+, r\d+", ops):
            return "fp_mov2"
        return "fp"
    if _BRANCH.fullmatch(mnemonic.lower()) or m in ("cbz", "cbnz"):
        return "branch"
    if m.startswith(("ldrd", "strd")):
        return "mem_double"
    if m.startswith(("ldm", "stm", "push", "pop")):
        return "multi"
    if m.startswith(("ldr", "str")):
        return "mem"
    if m in ("sdiv", "udiv"):
        return "div"
    if m.startswith("it"):
        return "it"
    return "alu"


def cycles(cls: str, ops: str, taken: bool, after_mem: bool) -> tuple[int, int]:
    """(lower, upper) cycles of one executed instruction of class ``cls``."""
    lo_p, hi_p = P_REFILL
    writes_pc = "pc" in ops.split(",")[0] or bool(re.search(r"\{[^}]*\bpc\b", ops))
    extra = (lo_p, hi_p) if (taken or writes_pc) else (0, 0)
    base = {"alu": (1, 1), "div": (2, 12), "it": (0, 1), "branch": (1, 1),
            "mem": (1 if after_mem else 2, 2), "mem_double": (3, 3), "fp": (1, 1),
            "fp_mov2": (2, 2), "fp_mac": (3, 3), "fp_div": (14, 14), "fp_mem": (2, 2)}
    if cls in ("multi", "fp_multi"):
        n = 1 + _nregs(ops)
        lo, hi = n, n
    else:
        lo, hi = base[cls]
    if cls == "branch" and not taken:
        extra = (0, 0)
    return lo + extra[0], hi + extra[1]


def _disassembly(elf: Path) -> dict[int, tuple[str, str, int]]:
    """address -> (mnemonic, operands, size in bytes) of every instruction."""
    out = {}
    text = run([tool("arm-none-eabi-objdump"), "-d", elf]).stdout
    for ln in text.splitlines():
        p = ln.split("\t")
        if len(p) >= 3 and re.fullmatch(r"\s*[0-9a-f]+:", p[0]) and p[2] != ".word":
            raw = p[1].split()
            out[int(p[0].strip()[:-1], 16)] = (p[2].strip(), p[3] if len(p) > 3 else "",
                                               2 * len(raw))
    return out


def _symbols(elf: Path) -> dict[str, int]:
    text = run([tool("arm-none-eabi-nm"), elf]).stdout
    return {p[2]: int(p[0], 16) & ~1 for p in map(str.split, text.splitlines())
            if len(p) == 3 and p[1] in "Tt"}


def build_mix(target: str, cases_c: Path, worst: list[int]) -> Path:
    """``mix.elf``: pil_step_mix.c with the cases and ``pil_mix_worst`` (the grid index of
    each case's worst accepted state)."""
    gcc = tool("arm-none-eabi-gcc")
    points = cases_c.parent / "pil_step_mix_points.c"
    atomic_write_text(points, "/* written by maglev_sym.embedded.pil_step_mix */\n"
                      f"const long pil_mix_worst[] = {{{', '.join(map(str, worst))}}};\n")
    tflags = TARGETS[target][0]
    inc = [f"-I{cases_c.parent}", f"-I{generated_sources()[0].parent}", f"-I{EMBEDDED_DIR}"]
    glue = [EMBEDDED_DIR / n for n in ("startup.c", "semihost.c", "pil_step_mix.c",
                                       "pil_step_loop.c")] + [cases_c, points]
    objs = [compile_object(gcc, s, [*FW_FLAGS, *tflags, *inc]) for s in glue]
    objs += [compile_object(gcc, s, [*object_flags(target), f"-I{s.parent}"],
                            f"{s.stem}_{target}") for s in generated_sources()]
    ld = EMBEDDED_DIR / "mps2.ld"
    return link(gcc, objs, [*tflags, "-nostartfiles", "-T", ld, "-Wl,--gc-sections",
                            "--specs=nano.specs", "--specs=nosys.specs"], "mix.elf",
                deps=[ld]).path


def _one_insn_per_block() -> list[str]:
    """QEMU's option for one instruction per translation block (renamed in 8.1)."""
    v = run([tool("qemu-system-arm"), "-version"]).stdout
    m = re.search(r"version (\d+)\.(\d+)", v)
    new = m is not None and (int(m.group(1)), int(m.group(2))) >= (8, 1)
    return ["-accel", "tcg,one-insn-per-tb=on"] if new else ["-singlestep"]


def _segments(log: Path, entries: set[int]) -> list[list[int]]:
    """The addresses executed by each call of a function of ``entries``, in order: from
    its entry to the return address (the ``bl`` before it + 4)."""
    segs: list[list[int]] = []
    cur: list[int] | None = None
    ret, prev = -1, -1
    with open(log) as fh:
        for ln in fh:
            m = _TRACE.match(ln)
            if not m:
                continue
            pc = int(m.group(1), 16)
            if cur is None and pc in entries:
                cur, ret = [], prev + 4
            if cur is not None:
                if pc == ret:
                    cur.append(pc)  # the return address closes the call (not counted)
                    segs.append(cur)
                    cur = None
                else:
                    cur.append(pc)
            prev = pc
    return segs


def _weigh(seg: list[int], dis: dict) -> dict:
    """Instructions, (lower, upper) cycles and the class counts of one call."""
    lo = hi = 0
    mix: dict[str, int] = {}
    after_mem = False
    for pc, nxt in zip(seg[:-1], seg[1:], strict=True):
        mn, ops, size = dis[pc]
        cls = classify(mn, ops)
        a, b = cycles(cls, ops, nxt != pc + size, after_mem)
        lo, hi = lo + a, hi + b
        mix[cls] = mix.get(cls, 0) + 1
        after_mem = cls == "mem"
    return {"instructions": len(seg) - 1, "cycles": (lo, hi), "mix": mix}


def run_mix(target: str, machine: str, cases_c: Path, step_names: list[str],
            worst: list[int], out: Path, timeout: float = RUN_LIMIT) -> list[dict]:
    """Per case (``step_names``: each case's ``<pf><controller>_step``), the typical and
    the worst step weighed (:func:`_weigh`); ValueError if the trace does not hold three
    calls per case."""
    elf = build_mix(target, cases_c, worst)
    log = out / "mix_exec.log"
    code, text, _, _ = run_qemu(elf, machine, timeout,
                                [*_one_insn_per_block(), "-d", "exec,nochain", "-D", log])
    syms = _symbols(elf)
    entries = [syms[n] for n in step_names]
    segs = _segments(log, set(entries))
    if code != 0 or "END" not in text or len(segs) != 3 * len(step_names):
        raise ValueError(f"instruction trace: exit {code}, {len(segs)} calls for "
                         f"{len(step_names)} cases: {text[-300:]}")
    dis = _disassembly(elf)
    log.unlink()  # tens of MB; the counts are kept
    return [{"typical": _weigh(segs[3 * j + 1], dis), "worst": _weigh(segs[3 * j + 2], dis)}
            for j in range(len(step_names))]
