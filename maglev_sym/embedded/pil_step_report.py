"""Section 4b of docs/EMBEDDED.md: the closed-loop PIL of the firmware step API
(:mod:`.pil_step`), written by ``python -m maglev_sym embedded pil-step`` into the existing
document (:func:`write_section`: between its markers, with its row of the summary) and by
``make embedded`` with the rest.

No wall-clock time is printed: every number is an instruction count (QEMU ``-icount``,
deterministic), a bit comparison or a count, so a rerun on the same tools writes the same
section (tests/test_embedded_pil_step.py checks that the checkout's is this run's).
"""

from __future__ import annotations

from pathlib import Path

from ..files.atomic_io import atomic_write_text
from ..spec.status import STATUS_TABLE
from .markdown import fmt, table
from .pil_step import PIL_STEP_CRITERIA, REFUSED_BOUND, STEP_BOUND, StepPilResult
from .pil_step_cases import DT, GRID_LEVELS, GRID_Z, N_SUB, SCENARIOS, TS, U_MAX
from .pil_step_compare import ICOUNT_SHIFT, SYSTICK_NS
from .toolchain import REPO

__all__ = ["BEGIN", "END", "VERDICT", "section_lines", "section_pil_step", "splice",
           "write_section"]

BEGIN, END = "<!-- pil-step: begin -->", "<!-- pil-step: end -->"
#: the summary row's name
VERDICT = "PIL step API cortex-m4f (closed loop, instructions)"
#: the clock of the time column, MHz (an STM32F4-class Cortex-M4F)
F_MHZ = 168.0


def _name(s) -> str:
    return STATUS_TABLE[s].macro if s is not None and 0 <= s < len(STATUS_TABLE) else str(s)


def _stop(lp) -> str:
    """How a loop ended: completed, refused by the step at t, or the plant's RK4 refused
    the interval after the last sample (the beam through the horizontal, u held)."""
    s = lp["end_status"]
    if s == 0:
        return "completed"
    if s is not None and s >= 100:
        return f"plant {_name(s - 100)} after {(lp['samples'] - 1) * TS:.3f} s"
    return f"step {_name(s)} at {lp['stop_k'] * TS:.3f} s"


def _totals(res: StepPilResult) -> dict:
    t = {"samples": 0, "rep": 0, "raw": 0, "raw_r": 0, "ulp": 0, "du": 0.0, "cases_raw": 0}
    for cr in res.cases:
        for lp in cr.loops.values():
            t["samples"] += lp["samples"]
            t["rep"] += lp["replay"]["u_identical"]
            t["raw"] += lp["raw"]["u_identical"]
            t["raw_r"] += lp["raw"]["r_identical"]
            t["ulp"] = max(t["ulp"], lp["raw"]["max_ulp"])
            t["du"] = max(t["du"], lp["raw"]["max_abs_du"])
    return t


def _loop_rows(res: StepPilResult) -> list:
    rows = []
    for cr in res.cases:
        row = [cr.plant, f"`{cr.controller}`"]
        for scen in SCENARIOS:
            lp = cr.loops.get(scen)
            row += ["n/a", "n/a"] if lp is None else [
                f"{lp['samples']} ({_stop(lp)})",
                f"{lp['step_mean_max'][0]:.0f} / {lp['step_mean_max'][1]}"]
        raw = [cr.loops[s]["raw"] for s in SCENARIOS if s in cr.loops]
        row += [f"{sum(v['u_identical'] for v in raw)} / {max(v['max_ulp'] for v in raw)}"]
        rows.append(row)
    return rows


def _cost_rows(res: StepPilResult) -> list:
    rows = []
    for cr in res.cases:
        ok = cr.grid.get(0, {})
        refused = [g["max"] for s, g in cr.grid.items() if s != 0]
        x, _, z = ok.get("at", ((), (), 0.0))
        lp = cr.loops.get("sine", {})
        law, oref = lp.get("checked_mean_max", (0, 0)), lp.get("old_ref_mean_max", (0, 0))
        ty, wo = cr.mix.get("typical", {}), cr.mix.get("worst", {})
        cyc = wo.get("cycles", (0, 0))
        rows.append([
            cr.plant, f"`{cr.controller}`", ok.get("max", "n/a"),
            "(" + ", ".join(fmt(v, ".3g") for v in x) + ")" + (f", z {z:g}" if cr.has_z else ""),
            max(refused) if refused else "n/a", max(b[2] for b in cr.bad) if cr.bad else "n/a",
            f"{law[0]:.0f} + {oref[0]:.0f}",
            f"{ty.get('instructions', 'n/a')}: {_range(ty.get('cycles'))}",
            f"{wo.get('instructions', 'n/a')}: {_range(cyc)}", f"{cyc[1] / F_MHZ:.1f}"])
    return rows


def _range(c) -> str:
    return "n/a" if not c else f"{c[0]}-{c[1]}"


def _intro(res: StepPilResult) -> list[str]:
    cal = ", ".join(f"n = {n}: {v}" for n, v in sorted(res.calibration.items()))
    return [
        "## 4b. Closed-loop PIL of the firmware step API\n",
        "Written by `python -m maglev_sym embedded pil-step` (`make pil`; also by `make "
        "embedded`); `maglev_sym/embedded/pil_step.py`. For every plant and controller of the "
        "registries, the float step (`<pf><controller>_init` / `_step` of "
        "`generated/<stem>_fw_f32.c`) runs on QEMU's Cortex-M4F (`mps2-an386`) in closed loop "
        f"with the plant simulated on the target in double (`<p>fw_plant_advance`, {N_SUB} RK4 "
        f"steps of {DT * 1e3:g} ms per sample), Ts = {TS * 1e3:g} ms, |u| <= {U_MAX:g} V, the "
        "declared gains, parameters and observer bandwidth, the measurements x1, x3 rounded to "
        "float. Scenarios (the paper's horizons), from rest at the reference's start: `sine` "
        "(the firmware oscillator `<pf>fw_sine_osc_next`, re-anchored every 1024 samples) and "
        "`bezier` (the checked API's `<pf>ref_bezier_ticks` at k Ts). The firmware prints every "
        "u, measurement and reference as hex bits.\n",
        "**Host replay.** The same C compiled natively (`pil_step_host.c`) runs the same init "
        "and steps on the target's measurements. A second firmware build (`pil_step_libm.c`, "
        "`-Wl,--wrap`) logs every float libm call (`sinf`, `cosf`, `expf`) with its argument "
        "and result; the host answers each of its own calls with the target's result for the "
        "same function and argument, or, in the raw replay, with glibc's. The instruction "
        "counts come from the build without the log. After each accepted sample the "
        "firmware also times the old call sequence (the checked API) on the same state.\n",
        f"**Instructions.** QEMU `-icount shift={ICOUNT_SHIFT}` advances the virtual clock "
        f"{2 ** ICOUNT_SHIFT} ns per instruction; SysTick counts the {1e3 / SYSTICK_NS:g} MHz "
        f"processor clock ({2 ** ICOUNT_SHIFT / SYSTICK_NS:g} counts per instruction, so the "
        "count is exact) and is read just before and after the `bl` of each call; the count "
        "is the call instruction plus everything it executes (libm included), the empty "
        f"bracket ({res.empty} instruction) subtracted. Counter check on a loop of n "
        f"`subs`/`bne` iterations (expected 2 n + 2: the `bl` and the `bx lr`): {cal}.\n",
        "Pass criteria:\n", *[f"* {k}: {v}" for k, v in PIL_STEP_CRITERIA.items()], ""]


def section_lines(res: StepPilResult) -> list[str]:
    """The section's Markdown lines, markers included."""
    t = _totals(res)
    L = [BEGIN, *_intro(res)]
    L.append(f"### Result: {'PASS' if res.passed else 'FAIL'}\n")
    L.append(
        f"* **Bit-exact:** {t['samples']} samples over {len(res.cases)} cases and "
        f"{len(SCENARIOS)} scenarios; with the target's libm results the host reproduces "
        f"**{t['rep']}** u (and every status and reference) bit for bit; "
        f"{res.mismatches} host libm calls lacked a target record ({res.unused} target calls "
        "the host's compiler merged, a repeated `sinf(x1)`). With glibc's libm: "
        f"{t['raw']} u bit-identical ({_per_plant(res)}), largest difference {t['ulp']} ulp "
        f"({fmt(t['du'])} V), {t['raw_r']} references bit-identical. So every difference "
        "is newlib's last bit of `sinf`/`cosf`, carried on by the observer and the integral "
        "states.")
    L.append(f"* Trace build vs timing build: u and statuses identical: {res.trace_is_timing}.")
    L.append(_worst(res))
    L.append(_refs(res) + "\n")
    stopped = [cr for cr in res.cases if cr.loops.get("bezier", {}).get("end_status")]
    L.append("Closed loops per case: samples per scenario and how the loop ended; "
             f"{len(stopped)} of {len(res.cases)} Bezier loops stop ("
             + ", ".join(sorted({cr.plant for cr in stopped})) + ": the beam's reference "
             "crosses the horizontal, x1 = 0, where with u held for Ts the crossing is not "
             "removable, docs/C_CONTRACT.md; the target and the host stop at the same sample); "
             "instructions per step, mean / max over the accepted samples; the raw replay "
             "(glibc's libm): u bit-identical / largest ulp.\n")
    L.append(table(["plant", "controller", "sine: samples", "sine: insn mean / max",
                    "bezier: samples", "bezier: insn mean / max",
                    "raw replay: identical / max ulp"], _loop_rows(res)))
    L.append(
        f"Worst case and cost per case. *Grid*: every state on {GRID_LEVELS} levels per "
        f"state over `Plant.state_range`, corners included, x {len(GRID_Z)} integral states "
        f"{GRID_Z} where the controller has one, x the 4 sine and 3 Bezier references of the "
        "grid (the observer's estimate set to the state; the step predicts and corrects from "
        "it): the largest accepted step and its state, the largest refused one (singular "
        "gap, zero current, estimate out of range); *refused samples*: measurements beyond "
        "the range, NaN, +-inf, references NaN, +inf. *Old sequence*: on the sine loop's "
        "samples, the checked API's law `<pf><controller>(x, ref, plant, gains[, umax])` on "
        "the state the step used, plus `<pf>ref_sine` at t = k Ts (both validate their "
        "parameters at every call; the step and the oscillator do it once, at init). "
        "*Cycles*: " + _cycle_text() + "\n")
    L.append(table(["plant", "controller", "grid worst (insn)", "at (x1, x2, x3)",
                    "grid refused max", "refused samples max", "old sequence: law + ref_sine",
                    "typical step: insn: cycles", "worst step: insn: cycles",
                    f"worst, us at {F_MHZ:g} MHz"], _cost_rows(res)))
    L.append(_cycles(res))
    if res.failures:
        L += ["Failures:\n", *[f"* {f}" for f in res.failures], ""]
    L.append(END)
    return L


def _per_plant(res: StepPilResult) -> str:
    """Per plant: raw-replay u identical of all, and float libm calls per sample."""
    out = []
    for plant in dict.fromkeys(cr.plant for cr in res.cases):
        lps = [lp for cr in res.cases if cr.plant == plant for lp in cr.loops.values()]
        n = sum(lp["samples"] for lp in lps)
        same = sum(lp["raw"]["u_identical"] for lp in lps)
        calls = sum(lp["libm_calls"] for lp in lps)
        out.append(f"{plant} {same} of {n}, {calls / max(n, 1):.3g} float libm calls per "
                   "sample")
    return "; ".join(out)


def _worst(res: StepPilResult) -> str:
    ok = [(g["max"], cr) for cr in res.cases for s, g in cr.grid.items() if s == 0]
    loops = [(lp["step_mean_max"][1], cr) for cr in res.cases for lp in cr.loops.values()]
    bad = [b[2] for cr in res.cases for b in cr.bad]
    if not ok or not loops:
        return "* No instruction count."
    (w, wc), (lw, lc) = max(ok, key=lambda v: v[0]), max(loops, key=lambda v: v[0])
    return (f"* **Worst case, inside the declared range:** {w} instructions "
            f"({wc.plant} `{wc.controller}`, grid); in the closed loops at most {lw} "
            f"({lc.plant} `{lc.controller}`). **Outside** (refused samples): at most "
            f"{max(bad)} instructions (bound {REFUSED_BOUND}; every accepted step within "
            f"{STEP_BOUND}), the documented status, u untouched, the context unchanged.")


def _refs(res: StepPilResult) -> str:
    parts = []
    for plant in dict.fromkeys(cr.plant for cr in res.cases):
        cr = next(c for c in res.cases if c.plant == plant)
        o, b = cr.loops["sine"]["ref_mean_max"], cr.loops["bezier"]["ref_mean_max"]
        parts.append(f"{plant}: oscillator {o[0]:.1f} / {o[1]} (the anchor), "
                     f"`ref_bezier_ticks` {b[0]:.0f} / {b[1]}")
    return "* References, instructions per sample (mean / max): " + "; ".join(parts) + "."


def _cycle_text() -> str:
    return ("QEMU counts instructions, not cycles; `pil_step_mix.c` runs the typical step "
            "(the second sample at the sine start) and the worst grid state under QEMU's "
            "instruction trace (`-d exec,nochain`, one instruction per block), and "
            "`pil_step_mix.py` weighs each executed instruction with the Cortex-M4 TRM's "
            "timings (lower bound: pipeline refill P = 1, consecutive loads pipelined, IT "
            "folded; upper: P = 3; zero-wait-state memory; `vdiv`/`vsqrt` 14). The trace "
            "counts the worst state's instructions exactly as the counter does, less the "
            "call.")


def _cycles(res: StepPilResult) -> str:
    w = [(cr.mix["worst"], cr) for cr in res.cases if "worst" in cr.mix]
    old = [(lp["checked_mean_max"][0] + lp["old_ref_mean_max"][0],
            lp["step_mean_max"][0] + lp["ref_mean_max"][0], cr)
           for cr in res.cases for s, lp in cr.loops.items() if s == "sine"]
    if not w or not old:
        return ""
    m, cr = max(w, key=lambda v: v[0]["cycles"][1])
    lo, hi = m["cycles"]
    o = max(old, key=lambda v: v[0])
    return (f"* **Cycles:** the worst accepted step ({cr.plant} `{cr.controller}`, "
            f"{m['instructions']} instructions) is {lo}-{hi} cycles (CPI "
            f"{lo / m['instructions']:.2f}-{hi / m['instructions']:.2f}), {hi / F_MHZ:.1f} us "
            f"at {F_MHZ:g} MHz: {100 * hi / F_MHZ / (TS * 1e6):.2f} % of the {TS * 1e3:g} ms "
            f"period. The old call sequence costs up to {o[0]:.0f} instructions per sample "
            f"({o[2].plant} `{o[2].controller}`, mean; the step with its oscillator: "
            f"{o[1]:.0f}); the issue quotes 1,335 instructions for it.\n")


def section_pil_step(r, L, verdict) -> None:
    """The section into the report ``L`` (``r["pil_step"]``: a result or None)."""
    res = r.get("pil_step")
    if res is None:
        verdict[VERDICT] = False
        return
    verdict[VERDICT] = res.passed
    L += section_lines(res)
    L.append("")


def splice(doc: str, section: str, passed: bool) -> str:
    """``doc`` with its step-PIL section (between the markers) replaced by ``section``
    (inserted before section 5 when absent) and its summary row set."""
    if BEGIN in doc and END in doc:
        head, rest = doc.split(BEGIN, 1)
        doc = head + section + rest.split(END, 1)[1]
    elif "\n## 5." in doc:
        head, rest = doc.split("\n## 5.", 1)
        doc = head + "\n" + section + "\n\n## 5." + rest
    else:
        doc = doc.rstrip("\n") + "\n\n" + section + "\n"
    row = f"| {VERDICT} | {'PASS' if passed else '**FAIL**'} |"
    lines = doc.split("\n")
    rows = [i for i, ln in enumerate(lines) if ln.startswith(f"| {VERDICT} |")]
    pil = [i for i, ln in enumerate(lines) if ln.startswith("| PIL ")]
    if rows:
        lines[rows[0]] = row
    elif pil:  # after the other PIL rows, as the report orders them
        lines.insert(pil[-1] + 1, row)
    elif "## Summary" in lines:
        i = lines.index("## Summary") + 1
        while i < len(lines) and not lines[i].startswith("|"):
            i += 1
        while i < len(lines) and lines[i].startswith("|"):
            i += 1
        lines.insert(i, row)
    return "\n".join(lines)


def write_section(res: StepPilResult, path: Path | None = None) -> Path:
    """Splice this run's section into ``path`` (default docs/EMBEDDED.md)."""
    path = Path(path or REPO / "docs" / "EMBEDDED.md")
    doc = path.read_text() if path.is_file() else "# Embedded-grade generated C\n"
    atomic_write_text(path, splice(doc, "\n".join(section_lines(res)), res.passed))
    return path
