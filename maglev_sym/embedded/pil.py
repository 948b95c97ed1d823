"""Processor-in-the-loop: the generated C on an emulated Cortex-M (QEMU), compared with the host.

``python -m maglev_sym.embedded pil``:

1. runs the paper's closed loop on the host (``simulate("nested", "sine", (0.4, 0,
   i_eq(0.4)), t_final=16)``) and writes its states and references, and a subset of
   points with the value of every per-point argument kind (``x``, ``u``, ``F``, ``t``,
   ``ref``: :func:`.points.trajectory_points`) and of every parameter kind, into
   ``pil_data.c`` / ``pil_data.h`` as exact hex floating literals, one ``pil_arg_<kind>``
   per kind of the manifest;
2. builds a bare-metal firmware (``startup.c``, ``semihost.c``, ``pil_main.c`` -- which
   calls every function of the header's ``MAGLEV_FOR_EACH_FUNCTION`` on those kinds --,
   ``pil_loop.c``, the generated ``maglev.c``, ``maglev_f32.c`` and the generated
   simulator ``maglev_sim.c``, newlib's libm) for the Cortex-M4F (``mps2-an386``) and
   the Cortex-M3 (``mps2-an385``, soft-float);
3. runs it on ``qemu-system-arm -M mps2-an38x -nographic -semihosting-config
   enable=on,target=native -kernel fw.elf`` (its work is the firmware's finite program;
   :data:`.toolchain.RUN_LIMIT` only guards against a hung QEMU); the firmware prints
   every result as hex bit patterns;
4. compares: target float vs host float (bits, ULP), target double vs host double,
   target float vs the double model (running-error ratio, :mod:`.precision`), the
   peak stack measured by painting, and two closed loops run on the target (the
   double simulator ``maglev_simulate``, and ``pil_loop_float``: double plant, float
   controller) against the host (``simulate`` and the same ``pil_loop.c`` compiled
   natively).

:mod:`.pil_data` writes the data, :mod:`.pil_compare` parses and compares; every object
comes from :mod:`.compile_cache` (the generated API objects are the Cortex-M objects of
:mod:`.cross`, compiled once per target).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..runtime.build import find_compiler
from ..runtime.simulation import simulate
from . import api, pil_errors, pil_ticks
from .compile_cache import compile_object, link
from .cross import compile_variant
from .pil_compare import (
    FnComparison,
    compare_fn,
    inputs_of_data,
    libm_explains,
    loop_deviation,
    parse_output,
)
from .pil_data import LOOP_DT, LOOP_T, PilData, record, write_data
from .toolchain import EMBEDDED_DIR, FLOAT_STRICT, RUN_LIMIT, TARGETS, build_dir, run, tool

__all__ = ["PIL_BOARDS", "PilResult", "build_firmware", "build_host_twin", "run_qemu", "run_pil",
           "PIL_CRITERIA"]

#: target -> QEMU machine
PIL_BOARDS = {"cortex-m4f": "mps2-an386", "cortex-m3": "mps2-an385"}
FW_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-ffunction-sections",
            "-fdata-sections"]

#: pass criteria of `make pil` (documented in docs/EMBEDDED.md)
PIL_CRITERIA = {
    "status": "every status code equals the host's (same variant, same inputs)",
    "bit_exact_up_to_libm": "on the recorded loop, u is bit-identical to the host's (same "
                            "variant) at every point where the target's and the host's libm "
                            "return bit-identical sin(x1) and cos(x1)",
    "float_vs_double": "target float within the running-error bound of the double model: "
                       "|f_target - f_double| <= 1 * 2^-24 * m",
    "same_variant": "target vs host of the same variant: |f_target - f_host| <= 2 u m "
                    "(both satisfy the running-error bound; u = 2^-24 float, 2^-53 double)",
    "loop_double": "maglev_simulate on the target vs on the host: relative state deviation "
                   "<= 1e-9 over 2 s",
    "loop_float": "pil_loop_float on the target vs its host twin: relative state deviation "
                  "<= 1e-5 over 2 s",
    "error_paths": "every function on the adversarial inputs of cases.adversarial_calls (NaN, "
                   "+-inf, subnormal and constraint-violating parameters, bad voltage limits, "
                   "singular x1, zero current, negative radicand), both variants: the "
                   "documented status and the outputs (pre-filled with a sentinel) untouched",
}


def build_firmware(target: str, out: Path, data_c: Path) -> Path:
    """Link ``fw.elf`` for ``target`` from cached objects: the glue and the generated
    simulator with :data:`FW_FLAGS`, the generated API as the strict cross objects."""
    gcc = tool("arm-none-eabi-gcc")
    src = api.sources()
    tflags = TARGETS[target][0]
    inc = [f"-I{data_c.parent}", f"-I{src['double'].parent}", f"-I{EMBEDDED_DIR}"]
    glue = [EMBEDDED_DIR / n for n in ("startup.c", "semihost.c", "pil_main.c", "pil_loop.c")]
    objs = [compile_object(gcc, s, [*FW_FLAGS, *tflags, *inc])
            for s in [*glue, data_c, src["sim"]]]
    objs += [compile_variant(target, v, "-O2") for v in ("double", "float")]
    ld = EMBEDDED_DIR / "mps2.ld"
    elf = link(gcc, objs, [*tflags, "-nostartfiles", "-T", ld, "-Wl,--gc-sections",
                           "-Wl,-Map=fw.map", "--specs=nano.specs", "--specs=nosys.specs"],
               "fw.elf", deps=[ld])
    return elf.path


def build_host_twin(out: Path, data_c: Path) -> Path:
    """``pil_loop.c`` + ``pil_host.c`` compiled natively (the float loop's host twin)."""
    cc = find_compiler()
    src = api.sources()
    g = src["double"].parent
    lib = [*FLOAT_STRICT, "-O2", f"-I{g}"]
    objs = [compile_object(cc, s, [*lib, f"-I{data_c.parent}", f"-I{EMBEDDED_DIR}"])
            for s in (EMBEDDED_DIR / "pil_host.c", EMBEDDED_DIR / "pil_loop.c", data_c)]
    objs += [compile_object(cc, src[v], lib) for v in ("double", "float")]
    return link(cc, objs, [], "pil_host").path


def run_qemu(elf: Path, machine: str, timeout: float = RUN_LIMIT, extra=()):
    """Boot ``elf`` on QEMU with semihosting; return (exit code, output, seconds, stderr).

    ``extra``: more QEMU options (the step PIL's ``-icount shift=N``).  QEMU writes the
    semihosting console (SYS_WRITE0) to stderr with ``-nographic``; the output returned is
    stdout followed by stderr.  The firmware's program is finite;
    ``timeout`` only stops a hung QEMU.
    """
    qemu = tool("qemu-system-arm")
    t0 = time.monotonic()
    p = run([qemu, "-M", machine, "-nographic", "-monitor", "none", "-serial", "null",
             "-semihosting-config", "enable=on,target=native", *extra, "-kernel", elf],
            timeout=timeout, check=False)
    return p.returncode, p.stdout + p.stderr, time.monotonic() - t0, p.stderr


@dataclass
class PilResult:
    target: str
    machine: str
    exit_code: int
    seconds: float
    complete: bool
    functions: dict = field(default_factory=dict)  # name -> FnComparison (subset)
    nested_trajectory: FnComparison | None = None
    stack: dict = field(default_factory=dict)  # (fn, variant) -> (typical, worst) bytes
    libm: dict = field(default_factory=dict)  # bit-exactness explained by libm
    loop_double: dict = field(default_factory=dict)
    loop_float: dict = field(default_factory=dict)
    text_size: dict = field(default_factory=dict)
    error_paths: dict = field(default_factory=dict)  # variant -> {calls, wrong_status, written}
    tick_paths: dict = field(default_factory=dict)  # the *_ticks entry points (pil_ticks)
    failures: list = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.failures


def _closed_loops(res: PilResult, parsed: dict, data: PilData, out: Path, data_c: Path) -> None:
    """The two closed loops run on the target against the host (and its float twin)."""
    host = simulate("nested", "sine", tuple(data.x0), t_final=LOOP_T, dt=LOOP_DT)
    tgt_d = np.array([parsed["L"]["d"][i] for i in sorted(parsed["L"]["d"])])
    res.loop_double = loop_deviation(tgt_d, np.column_stack([host.x, host.u]))
    res.loop_double["status"] = parsed["R"].get("d")
    twin = build_host_twin(out, data_c)
    twin_out = parse_output(run([twin], timeout=RUN_LIMIT).stdout)
    tgt_f = np.array([parsed["L"]["f"][i] for i in sorted(parsed["L"]["f"])])
    host_f = np.array([twin_out["L"]["f"][i] for i in sorted(twin_out["L"]["f"])])
    res.loop_float = loop_deviation(tgt_f, host_f)
    res.loop_float["status"] = parsed["R"].get("f")
    res.loop_float["host_status"] = twin_out["R"].get("f")
    vs = loop_deviation(tgt_f, np.column_stack([host.x, host.u]))
    res.loop_float["vs_double_max_abs"] = vs["max_abs"]
    res.loop_float["vs_double_max_rel_state"] = vs["max_rel_state"]


def run_pil(target: str = "cortex-m4f", base: Path | None = None, data: PilData | None = None,
            timeout: float = RUN_LIMIT) -> PilResult:
    """Build, run and compare one target. Never raises on a mismatch: see ``.failures``."""
    data = data or record()
    out = build_dir(f"pil_{target}", base)
    data_c = out / "pil_data.c"
    write_data(data, data_c)
    elf = build_firmware(target, out, data_c)
    size = run([tool("arm-none-eabi-size"), "-A", elf]).stdout
    sizes = {ln.split()[0]: int(ln.split()[1]) for ln in size.splitlines()[2:]
             if len(ln.split()) >= 3 and ln.split()[0].startswith(".")}
    machine = PIL_BOARDS[target]
    code, text, secs, err = run_qemu(elf, machine, timeout)
    (out / "qemu_stdout.txt").write_text(text)
    res = PilResult(target, machine, code, secs, False, text_size=sizes)
    parsed = parse_output(text)
    res.complete = parsed["begin"] and parsed["end"] and code == 0
    if not res.complete:
        res.failures.append(f"firmware did not complete (exit {code}): {text[-800:]}")
        return res
    # 1. the recorded closed loop
    res.nested_trajectory = compare_fn(
        "nested", inputs_of_data("nested", data, False),
        {i: (s, [v]) for i, (s, v) in parsed["N"]["f"].items()},
        {i: (s, [v]) for i, (s, v) in parsed["N"]["d"].items()}, 1)
    # 2. every function on the subset
    for f in api.functions():
        res.functions[f.name] = compare_fn(f.name, inputs_of_data(f.name, data, True),
                                           parsed["S"][(f.name, "f")],
                                           parsed["S"][(f.name, "d")], f.n_out)
    res.libm = libm_explains(data, parsed)
    res.stack = parsed["K"]
    # 3. closed loops
    _closed_loops(res, parsed, data, out, data_c)
    res.error_paths = pil_errors.judge(parsed)
    res.tick_paths = pil_ticks.judge(parsed)
    _judge(res)
    return res


def _judge(res: PilResult) -> None:
    for v, d in res.libm.items():
        if d["u_differs_where_libm_agrees"]:
            res.failures.append(f"variant {v}: u differs from the host at "
                                f"{d['u_differs_where_libm_agrees']} points where libm agrees")
    comps = [("nested (trajectory)", res.nested_trajectory)] + list(res.functions.items())
    for name, c in comps:
        if c.status_mismatch:
            res.failures.append(f"{name}: {c.status_mismatch} status codes differ from the host")
        if c.max_ratio_vs_double > 1.0:
            res.failures.append(f"{name}: float vs double ratio {c.max_ratio_vs_double:.3g} > 1")
        if c.f_max_same_ratio > 2.0:
            res.failures.append(f"{name}: target vs host float ratio {c.f_max_same_ratio:.3g} > 2")
    for lp in (res.loop_double, res.loop_float):
        if lp["rows"] != lp["rows_expected"]:
            res.failures.append(f"closed loop: {lp['rows']} rows, expected {lp['rows_expected']}")
    if res.loop_double.get("status") != 0 or res.loop_double["max_rel_state"] > 1e-9:
        res.failures.append(f"double closed loop: {res.loop_double}")
    if res.loop_float.get("status") != 0 or res.loop_float["max_rel_state"] > 1e-5:
        res.failures.append(f"float closed loop: {res.loop_float}")
    for v, e in res.error_paths.items():
        if e["missing"] or e["wrong_status"] or e["written"]:
            res.failures.append(f"error paths ({v}): {e['missing']} missing, "
                                f"{e['wrong_status']} wrong statuses, {e['written']} wrote "
                                f"outputs: {e['examples']}")
    for v, e in res.tick_paths.items():
        if e["missing"] or e["wrong_status"] or e["written"] or e.get("accuracy_ratio", 0) > 1:
            res.failures.append(f"tick entry points ({v}): {e}")
    for (fn, v), (_, b) in res.stack.items():
        if not 0 < b < 16384:
            res.failures.append(f"stack probe of {fn} ({v}) gave {b} bytes")
