"""Closed-loop processor-in-the-loop of the firmware step API (issue 25 item 3).

``python -m maglev_sym embedded pil-step``:

1. :mod:`.pil_step_cases` writes ``pil_step_cases.c``: one case per plant and controller of
   the registries (the float ``<pf><controller>_init`` / ``_step`` of
   ``generated/<stem>_fw_f32.c``; the plant in double, ``<p>fw_plant_advance``), the
   paper's sine (the firmware oscillator) and Bezier (``<pf>ref_bezier_ticks``) scenarios,
   a grid of states over the plant's declared range and samples the step must refuse;
2. two firmwares for the Cortex-M4F link the same objects (``pil_step_main.c``,
   ``pil_step_loop.c``, the cases, every plant's checked and firmware API): the *trace*
   build also links ``pil_step_libm.c`` (``--wrap``: every float libm call logged with its
   argument and result), the *timing* build does not; each runs on ``qemu-system-arm -M
   mps2-an386``, the timing build with ``-icount shift=8`` (one instruction every 256 ns
   of virtual time) and SysTick read around each call (:mod:`.pil_step_compare`);
3. the host twin (``pil_step_host.c``, the same C compiled natively) replays the trace
   firmware's samples: the same init and steps on the target's measurements, once with
   every float libm call answered by the target's logged result and once with glibc's;
4. compares: the target's u, statuses and references against both replays (bits, ulp),
   the trace build against the timing build, the counter against a known loop, and
   judges the instruction counts (the closed loops, the grid, the refused samples).

:mod:`.pil_step_report` renders the result into docs/EMBEDDED.md.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..controllers import controllers
from ..runtime.build import find_compiler
from ..spec.status import Status
from . import api
from .compile_cache import compile_object, link
from .cross import object_flags
from .pil import FW_FLAGS, PIL_BOARDS, run_qemu
from .pil_step_cases import GRID_Z, SCENARIOS, generated_sources, write_cases
from .pil_step_compare import (
    ICOUNT_SHIFT,
    SYSTICK_NS,
    compare_replay,
    instructions,
    parse_host,
    parse_target,
)
from .pil_step_mix import run_mix
from .toolchain import EMBEDDED_DIR, FLOAT_STRICT, RUN_LIMIT, TARGETS, build_dir, run, tool

__all__ = ["PIL_STEP_CRITERIA", "STEP_BOUND", "REFUSED_BOUND", "StepPilResult", "CaseResult",
           "generated_sources", "build_firmware", "build_host", "run_step_pil"]

#: bounds the tests and the judge put on instruction counts (deterministic, not time):
#: one step of any case, and a refused sample (status without the law)
STEP_BOUND, REFUSED_BOUND = 5000, 200
_WRAP = ("sinf", "cosf", "expf")

PIL_STEP_CRITERIA = {
    "complete": "both firmware builds ran every case's init and closed loop over both "
                "scenarios to the end or to the first refused sample, and the grid",
    "bit_exact": "the host twin, answering each float libm call with the target's result "
                 "for the same function and argument, reproduces every u, status and "
                 "reference bit for bit; none of its calls lacks a target record",
    "trace_is_timing": "the timing build (no libm log) prints the same u and statuses as "
                       "the trace build",
    "counter": "the instruction counter on a loop of n two-instruction iterations gives "
               "2 n + 2 (the call and the return) for n = 1 ... 10^4",
    "trace_is_counter": "the instruction trace of the worst grid state (pil_step_mix) "
                        "counts the counter's instructions, less the call",
    "bounded": f"every step of the closed loops and of the grid within {STEP_BOUND} "
               f"instructions; every refused sample within {REFUSED_BOUND}, with the "
               "documented status, u untouched and the context unchanged",
}


def build_firmware(target: str, cases_c: Path, trace: bool) -> Path:
    """``fw.elf`` (timing) or, with ``trace``, the build that logs the float libm calls."""
    gcc = tool("arm-none-eabi-gcc")
    tflags = TARGETS[target][0]
    g = api.generated()
    inc = [f"-I{cases_c.parent}", f"-I{g}", f"-I{EMBEDDED_DIR}"]
    glue = [EMBEDDED_DIR / n for n in ("startup.c", "semihost.c", "pil_step_main.c",
                                       "pil_step_loop.c")] + [cases_c]
    if trace:
        glue.append(EMBEDDED_DIR / "pil_step_libm.c")
    objs = [compile_object(gcc, s, [*FW_FLAGS, *tflags, *inc]) for s in glue]
    objs += [compile_object(gcc, s, [*object_flags(target), f"-I{g}"], f"{s.stem}_{target}")
             for s in generated_sources()]
    ld = EMBEDDED_DIR / "mps2.ld"
    wrap = [f"-Wl,--wrap={f}" for f in _WRAP] if trace else []
    elf = link(gcc, objs, [*tflags, "-nostartfiles", "-T", ld, "-Wl,--gc-sections", *wrap,
                           "--specs=nano.specs", "--specs=nosys.specs"],
               "trace.elf" if trace else "fw.elf", deps=[ld])
    return elf.path


def build_host(cases_c: Path) -> Path:
    """``pil_step_host.c`` with the loop, the cases and the generated C, natively."""
    cc = find_compiler()
    g = api.generated()
    flags = [*FLOAT_STRICT, "-O2", f"-I{g}"]
    glue = [EMBEDDED_DIR / "pil_step_host.c", EMBEDDED_DIR / "pil_step_loop.c", cases_c]
    objs = [compile_object(cc, s, [*flags, f"-I{cases_c.parent}", f"-I{EMBEDDED_DIR}"])
            for s in glue]
    objs += [compile_object(cc, s, flags) for s in generated_sources()]
    wrap = [f"-Wl,--wrap={f}" for f in (*_WRAP, "sincosf")]
    return link(cc, objs, wrap, "pil_step_host").path


@dataclass
class CaseResult:
    """One plant and controller: per scenario the loop's numbers, the grid per status,
    the refused samples."""

    plant: str
    controller: str
    has_z: bool = False  # the controller has states (the grid's z applies)
    loops: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)  # status -> {count, mean, max, at}
    grid_checked: dict = field(default_factory=dict)  # the checked law on the grid
    mix: dict = field(default_factory=dict)  # typical / worst: instructions, cycles, mix
    bad: list = field(default_factory=list)  # (status, expected, insns, untouched, same)


@dataclass
class StepPilResult:
    target: str
    machine: str
    complete: bool = False
    exit_codes: tuple = ()
    seconds: dict = field(default_factory=dict)  # wall time of the runs (not in the docs)
    calibration: dict = field(default_factory=dict)  # n -> instructions of the bracket
    empty: int = 0  # instructions of the empty bracket (subtracted)
    cases: list = field(default_factory=list)
    trace_is_timing: bool = False
    mismatches: int | None = None  # host calls without a target record (substituted run)
    unused: int | None = None  # target records the host did not ask for (merged calls)
    failures: list = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.failures


def _stats(v: np.ndarray) -> tuple[float, int]:
    return (float(v.mean()), int(v.max())) if v.size else (float("nan"), 0)


def _loop(res, run, tr, rep, raw) -> dict:
    """One loop's numbers: counts from the timing build ``run``, libm calls from the trace
    build ``tr``, the two replays."""
    ok = run.status == 0
    step = instructions(run.step_ticks[ok], res.empty)
    ref = instructions(run.ref_ticks, res.empty)
    old = ok & (run.checked_ticks > 0)
    law = instructions(run.checked_ticks[old], res.empty)
    oref = instructions(run.old_ref_ticks[old & (run.old_ref_ticks > 0)], res.empty)
    d = {"samples": len(run.k), "init_status": run.init_status, "end_status": run.end_status,
         "libm_calls": tr.libm_calls, "overflow": tr.overflow,
         "step_mean_max": _stats(step), "ref_mean_max": _stats(ref),
         "checked_mean_max": _stats(law), "old_ref_mean_max": _stats(oref),
         "replay": rep, "raw": raw}
    d["stop_k"] = int(run.k[-1]) if len(run.k) and run.status[-1] != 0 else None
    return d


def _grid(res, sp_, stats) -> dict:
    out = {}
    nr, nz = len(sp_.grid_r), len(GRID_Z)
    for s, (count, total, mx, at) in stats.items():
        ix, rest = divmod(at, nr * nz)
        ir, iz = divmod(rest, nz)
        mean = total / count * SYSTICK_NS / 2.0**ICOUNT_SHIFT - res.empty
        out[s] = {"count": count, "mean": mean,
                  "max": int(instructions(mx, res.empty)),
                  "at": (tuple(sp_.grid_x[ix]), tuple(sp_.grid_r[ir]), GRID_Z[iz])}
    return out


def _assemble(res: StepPilResult, sps, cases, trace, timing, rep, raw) -> None:
    for j, c in enumerate(cases):
        sp_ = sps[c.plant]
        cr = CaseResult(sp_.plant.name, c.controller, bool(controllers()[c.controller].states))
        for si, name in enumerate(SCENARIOS):
            run = timing["loops"].get((j, si))
            tr = trace["loops"].get((j, si))
            if run is None or tr is None:
                res.failures.append(f"{cr.plant}/{cr.controller}/{name}: no closed loop")
                continue
            cr.loops[name] = _loop(res, run, tr, compare_replay(tr, rep["samples"].get((j, si))),
                                   compare_replay(tr, raw["samples"].get((j, si))))
        cr.grid = _grid(res, sp_, timing["grid"].get(j, {}))
        cr.grid_checked = _grid(res, sp_, timing["grid_checked"].get(j, {}))
        for b in range(len(sp_.bad_y)):
            s, ticks, untouched, same = timing["bad"].get((j, b), (-9, 0, 0, 0))
            cr.bad.append((s, sp_.bad_status[b], int(instructions(ticks, res.empty)),
                           untouched, same))
        res.cases.append(cr)


def _same_u(trace: dict, timing: dict) -> bool:
    keys = set(trace["loops"]) | set(timing["loops"])
    return all(k in trace["loops"] and k in timing["loops"]
               and np.array_equal(trace["loops"][k].u, timing["loops"][k].u)
               and np.array_equal(trace["loops"][k].status, timing["loops"][k].status)
               for k in keys)


def run_step_pil(target: str = "cortex-m4f", base: Path | None = None,
                 timeout: float = RUN_LIMIT) -> StepPilResult:
    """Build, run and compare (module docstring). Never raises on a mismatch: see
    ``.failures``."""
    out = build_dir(f"pil_step_{target}", base)
    cases_c = out / "pil_step_cases.c"
    sps, cases = write_cases(cases_c)
    machine = PIL_BOARDS[target]
    res = StepPilResult(target, machine)
    texts = {}
    codes = []
    for kind, extra in (("trace", ()), ("timing", ("-icount", f"shift={ICOUNT_SHIFT}"))):
        elf = build_firmware(target, cases_c, kind == "trace")
        code, text, secs, _ = run_qemu(elf, machine, timeout, extra)
        (out / f"qemu_{kind}.txt").write_text(text)
        texts[kind] = text
        codes.append(code)
        res.seconds[kind] = secs
    res.exit_codes = tuple(codes)
    trace, timing = parse_target(texts["trace"]), parse_target(texts["timing"])
    res.complete = all(p["begin"] and p["end"] for p in (trace, timing)) and codes == [0, 0]
    if not res.complete:
        res.failures.append(f"firmware did not complete (exit {codes}): "
                            f"{texts['timing'][-400:]}{texts['trace'][-400:]}")
        return res
    host = build_host(cases_c)
    t0 = time.monotonic()
    rep = parse_host(run([host, "replay"], input=texts["trace"], timeout=timeout).stdout)
    raw = parse_host(run([host, "replay-raw"], input=texts["trace"], timeout=timeout).stdout)
    res.seconds["host"] = time.monotonic() - t0
    res.mismatches, res.unused = rep["mismatches"], rep["unused"]
    res.empty = int(instructions(timing["calibration"].get(0, 0)))
    res.calibration = {n: int(instructions(v, res.empty))
                       for n, v in timing["calibration"].items() if n > 0}
    res.trace_is_timing = _same_u(trace, timing)
    _assemble(res, sps, cases, trace, timing, rep, raw)
    worst = [timing["grid"].get(j, {}).get(0, (0, 0, 0, 0))[3] for j in range(len(cases))]
    names = [f"{sps[c.plant].plant.float_prefix}{c.controller}_step" for c in cases]
    try:
        for cr, m in zip(res.cases, run_mix(target, machine, cases_c, names, worst, out,
                                            timeout), strict=True):
            cr.mix = m
    except ValueError as exc:
        res.failures.append(str(exc))
    _judge(res, len(cases))
    return res


def _judge_loops(res: StepPilResult, cr: CaseResult) -> None:
    name = f"{cr.plant}/{cr.controller}"
    for scen, lp in cr.loops.items():
        rp = lp["replay"]
        if lp["init_status"] != 0 or lp["samples"] == 0 or lp["overflow"]:
            res.failures.append(f"{name}/{scen}: init status {lp['init_status']}, "
                                f"{lp['samples']} samples, log overflow {lp['overflow']}")
        n = lp["samples"]
        if not (rp["host_samples"] == rp["u_identical"] == rp["r_identical"] == n):
            res.failures.append(f"{name}/{scen}: with the target's libm, {rp['u_identical']} "
                                f"of {n} u and {rp['r_identical']} references bit-identical "
                                f"(first difference at sample {rp['first_difference']})")
        if lp["step_mean_max"][1] > STEP_BOUND:
            res.failures.append(f"{name}/{scen}: a step took {lp['step_mean_max'][1]} "
                                f"instructions (bound {STEP_BOUND})")


def _judge(res: StepPilResult, n_cases: int) -> None:
    if len(res.cases) != n_cases:
        res.failures.append(f"{len(res.cases)} cases, expected {n_cases}")
    if res.mismatches != 0:
        res.failures.append(f"{res.mismatches} libm calls of the host without a target record")
    if not res.trace_is_timing:
        res.failures.append("the timing build's u differ from the trace build's")
    bad_cal = {n: v for n, v in res.calibration.items() if v != 2 * n + 2}
    if bad_cal or len(res.calibration) < 3:
        res.failures.append(f"instruction counter: {res.calibration} (expected 2 n + 2)")
    for cr in res.cases:
        _judge_loops(res, cr)
        name = f"{cr.plant}/{cr.controller}"
        w = cr.mix.get("worst", {}).get("instructions")
        if w is None or cr.grid.get(0, {}).get("max") != w + 1:  # + the call
            res.failures.append(f"{name}: the trace counts {w} instructions for the worst "
                                f"grid state, the counter {cr.grid.get(0, {}).get('max')}")
        ok = cr.grid.get(int(Status.OK))
        if ok is None or ok["max"] > STEP_BOUND:
            res.failures.append(f"{name}: grid {cr.grid}")
        for j, (s, want, n, untouched, same) in enumerate(cr.bad):
            if s != want or n > REFUSED_BOUND or not untouched or not same:
                res.failures.append(f"{name}: refused sample {j}: status {s} (expected {want}), "
                                    f"{n} instructions, u untouched {untouched}, context "
                                    f"unchanged {same}")
