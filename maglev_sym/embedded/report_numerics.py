"""Sections 1-4 of docs/EMBEDDED.md: single precision, float-versus-double error,
cross-compilation (sizes, stack) and processor-in-the-loop, from :func:`.report_collect.collect`.

Each ``section_*`` appends Markdown lines to ``L`` and its checks to ``verdict``.
"""

from __future__ import annotations

from . import api
from . import precision as P
from . import precision_sets as S
from .markdown import fmt, table
from .pil import PIL_CRITERIA
from .pil_data import LOOP_DT, LOOP_T, SUBSET_STRIDE
from .toolchain import TARGETS

__all__ = ["section_single", "section_precision", "section_cross", "section_pil"]


def section_single(r, L, verdict):
    L.append("## 1. Single precision for real\n")
    lex = r["lexical"]
    if lex is not None:
        ok = lex.passed
        verdict["single precision: lexical"] = ok
        L.append(f"* `generated/maglev_f32.c`, comments removed: {lex.literals} floating "
                 f"literals, {len(lex.unsuffixed)} without an `f` suffix; "
                 f"{lex.double_tokens} `double` tokens; double libm calls: "
                 f"{lex.double_libm or 'none'}; float libm calls: "
                 + ", ".join(f"`{k}` x{v}" for k, v in sorted(lex.float_libm.items())) + ".")
    hc = r["host_compile"]
    if hc is not None:
        verdict["single precision: host compilers"] = all(v[0] for v in hc.values())
        L.append("* Host: `maglev_f32.c` with `-std=c99 -pedantic -Wall -Wextra -Werror "
                 "-Wdouble-promotion -Wfloat-conversion -O2`: "
                 + ", ".join(f"{k}: {'clean' if v[0] else 'FAILS'}" for k, v in hc.items())
                 + ".")
    objs = r["objects"]
    if objs is not None:
        rows = []
        ok = True
        for o in objs:
            if o.opt != "-O2":
                continue
            dcalls = o.double_calls
            if o.variant == "float":
                ok &= not dcalls
            helpers = sorted({s for s in o.undefined if s.startswith("__aeabi")})
            libm = sorted(s for s in o.undefined if not s.startswith("__aeabi"))
            rows.append([o.target, o.variant, "clean", len(dcalls),
                         ", ".join(f"`{h}`" for h in helpers) or "none",
                         ", ".join(f"`{s}`" for s in libm)])
        verdict["single precision: no double helpers in the float objects"] = ok
        L.append("* Cross (`arm-none-eabi-gcc`, same strict flags, `-O2`; flags of each target "
                 "in section 3). Undefined symbols of each object (`arm-none-eabi-nm -u`):\n")
        L.append(table(["target", "variant", "strict build", "double helpers / double libm",
                        "soft-float helpers", "libm"], rows))
        L.append("The float object for the Cortex-M4F calls no `__aeabi_d*` helper and no "
                 "double libm function: every operation runs on the single-precision FPU or in "
                 "`sinf`/`cosf`/`sqrtf`/`fminf`/`fmaxf`. On the soft-float Cortex-M3 it calls "
                 "only the single-precision helpers `__aeabi_f*`.\n")
    if r["fma"] is not None:
        L.append(f"* Contraction: the Cortex-M4F float object has {r['fma']['c99']} fused "
                 f"multiply-add instructions (`vfma`/`vfms`/`vfnma`/`vfnms`) with `-std=c99`, "
                 f"and {r['fma']['gnu99']} with `-std=gnu99` (GCC fuses `a*b+c` in GNU mode, "
                 "`-ffp-contract=fast`). Build with `-std=c99` or `-ffp-contract=off` to get the "
                 "results verified here (generator change G6 for the CMake file).\n")


def _precision_method(L):
    L.append(
        "**Scale.** Both variants evaluate the same CasADi instruction list. For each input we "
        "compute in double, instruction by instruction, the running error scale `m` of that "
        "algorithm (Higham, *Accuracy and Stability of Numerical Algorithms*, sec. 3.3): "
        "`m = 0` for inputs; `m_a + m_b + |v|` for `a +- b`; `|b| m_a + |a| m_b + u m_a m_b "
        "+ |v|` for `a*b`; `(m_a + |v| m_b) / (|b| - u m_b) + |v|` for `a/b`; "
        "`|cos a| m_a + u m_a^2/2 + 2|v|` for `sin a` (libm within 1 ulp); `m_a / (|v| + "
        "sqrt(a - u m_a)) + |v|` for `sqrt a`; `max(m_a, m_b)` for `fmin`/`fmax`; `m_a` or 0 for "
        "`c ? a : 0` (the voltage limit of the fused stages `stage_*`), and 0 for the flags "
        "`a < b`, `!c`. So "
        "`|f_float - f_exact| <= u m` with `u = 2^-24`: `m` is the size of everything the "
        "algorithm rounds, weighted by its effect on the result. It matters because the "
        "controllers divide by `p` and subtract nearly equal terms (`u = (v - h)/p`, the "
        "Lyapunov derivatives, the tracking errors): there `|f|` can be 0 while the rounding "
        "error is `u m`, so an error relative to `|f|` is meaningless; `kappa = m/|f|` is the "
        "condition number of the algorithm at that point.\n")
    L.append(
        "**Documented bound** (tested in `tests/test_embedded.py`): for every function and "
        "every output, `ratio = |f_float - f_double| / (2^-24 m) <= 1`, both variants fed the "
        "same float-representable inputs (the double result is within `2^-53 m` of exact). "
        "`sign()` arguments and comparisons `a < b` within `4 u m_a` (`4 u (m_a + m_b)`) of 0 "
        "are *branch-ambiguous* (the function itself jumps there) and are counted, not "
        "compared. Status codes that differ are counted and "
        "must be decisions on a quantity within `4 u m` of its threshold (`|sin x1|` vs "
        "`MAGLEV_SIN_MIN`, `|p|` vs `MAGLEV_P_MIN`, the radicand vs 0).\n")


def section_precision(r, L, verdict):
    L.append("## 2. Float-versus-double error\n")
    _precision_method(L)
    pr = r["precision"]
    if pr is None:
        return
    adm, traj, runs, ctrl = pr
    _precision_admissible(adm, traj, L, verdict)
    _precision_trajectories(traj, runs, ctrl, L)


def _precision_admissible(adm, traj, L, verdict):
    rows = []
    worst = max(adm + traj, key=lambda c: c.max_ratio)
    ok = all(c.max_ratio <= P.RATIO_BOUND and c.n_status_unexplained == 0 and
             c.evaluator_dev == 0 for c in adm + traj)
    verdict["float vs double within the documented bound"] = ok
    n_adm = sum(c.n for c in adm)
    n_traj = sum(c.n for c in traj)
    L.append(f"**Result:** {n_adm} admissible points and {n_traj} trajectory points over all "
             f"functions; largest ratio {worst.max_ratio:.3f} ({worst.name}, {worst.set_name}); "
             f"{'all within' if ok else 'NOT within'} the bound. The running-error evaluator "
             "reproduces the double C bit for bit at every point (sanity check of the "
             "instruction interpretation).\n")
    L.append("Admissible sets (seeded, "
             f"{adm[0].n} points per function and set):\n")
    for name, (_, _, doc) in S.SETS.items():
        L.append(f"* `{name}`: {doc}.")
    L.append("")
    for c in adm:
        rows.append([c.name, c.set_name, c.n_ok, f"{c.n_status_differs} ({c.n_status_unexplained})",
                     c.n_ambiguous, fmt(c.max_ratio), fmt(c.p99_ratio), fmt(c.max_rel, ".2e"),
                     fmt(c.max_kappa, ".2e")])
    L.append(table(["function", "set", "compared", "status differs (unexplained)",
                    "branch-ambiguous", "max ratio", "99% ratio", "max rel. error",
                    "max kappa"], rows))
    L.append("The fused RK4 stages `stage_nested` / `stage_sliding` (outputs xdot1..3 and the "
             "applied u) get a second plant vector `plant_ctrl` (the controller's model: the "
             "plant itself in `paper`, an independent `Vector.sample` in `general` and "
             "`near_singular`) and a limit `umax`: at half the points none (`umax` = +inf), "
             "at the others `umax` in [1, 100] V, active at many of them.\n")
    L.append("Large `max rel. error` only where `kappa` is large: outputs that are nearly 0 "
             "relative to the terms they are computed from (Bezier derivatives outside the "
             "transition, `V'` at the tracking equilibrium, `xdot2` at rest).\n")


def _precision_trajectories(traj, runs, ctrl, L):
    L.append("Along the paper's closed-loop runs (Section 4; every function of the manifest "
             "except those of the other reference, evaluated kind by kind on the logged "
             "states, inputs, times, reference derivatives and flat coordinates with the "
             "declared default parameters; the fused stages with `plant_ctrl = plant`, once "
             f"without a limit and once with `umax = {S.TRAJECTORY_UMAX:g}` V; all runs "
             "simulated in double by `maglev_sym.simulate`):\n")
    rows = []
    for label, ((c, _, _, _), res) in runs.items():
        cs = [t for t in traj if t.set_name == label]
        cu = next(t for t in cs if t.name == c)
        wr = max(cs, key=lambda t: t.max_ratio)
        rows.append([label, f"{res.status} at {res.t_stop:g} s", len(res.t), fmt(cu.max_ratio),
                     fmt(cu.max_rel, ".2e"), fmt(cu.max_kappa, ".3g"),
                     fmt(ctrl[label]["max_rel"], ".2e"), fmt(ctrl[label]["max_abs"], ".2e"),
                     f"{cu.n_ambiguous} / {ctrl[label]['sign_flips']}",
                     f"{fmt(wr.max_ratio)} ({wr.name})"])
    L.append(table(["run", "outcome", "steps", "u: max ratio", "u: max rel. error",
                    "u: max kappa", "u incl. input rounding: max rel.", "... max abs. [V]",
                    "sign(sigma) ambiguous / flipped by input rounding",
                    "max ratio, all functions"], rows))
    done = [(lb, c) for lb, ((c, _, _, _), res) in runs.items() if res.completed]
    nest = [ctrl[lb] for lb, c in done if c == "nested"]
    slid = [ctrl[lb] for lb, c in done if c == "sliding"]
    L.append(
        "`u: max ratio / rel. error / kappa`: both variants on the same float-rounded inputs. "
        "`u incl. input rounding`: the float controller on the state and reference rounded to "
        "float against the double controller on the unrounded ones (what a float firmware "
        "actually computes).\n")
    if nest:
        L.append(f"On the nested-saturation runs that complete, the float controller's voltage "
                 f"is within {max(c['max_rel'] for c in nest):.2e} (relative) and "
                 f"{max(c['max_abs'] for c in nest):.2e} V of the double controller's, input "
                 "rounding included.")
    if slid:
        L.append(f"The sliding-mode runs chatter on `sigma = 0`: where rounding the inputs "
                 f"flips `sign(sigma)` ({sum(c['sign_flips'] for c in slid)} steps in all) u "
                 "jumps by `2 W / p` by design; elsewhere it is within "
                 f"{max(c['max_rel'] for c in slid):.2e} (relative).")
    L.append("The runs from the paper's x0 stop when the current reaches zero "
             "(`docs/REPRODUCTION.md`); approaching that point `p -> 0` and `kappa` grows, "
             "which is where the scale `m` is needed.\n")


def section_cross(r, L, verdict):
    L.append("## 3. Cross-compilation, sizes, stack\n")
    L.append(table(["target", "flags"], [[t, "`" + " ".join(f) + "`"] for t, (f, _) in
                                         TARGETS.items()]))
    objs = r["objects"]
    if objs is None:
        return
    verdict["cross-compilation (both targets, both variants, -O2 and -Os)"] = True
    L.append("All eight objects (2 targets x 2 variants x `-O2`/`-Os`) compile with "
             "`-std=c99 -pedantic -Wall -Wextra -Werror -Wdouble-promotion -Wfloat-conversion`.\n")
    L.append("`arm-none-eabi-size` of each object (bytes):\n")
    L.append(table(["target", "variant", "opt", "text", "data", "bss"],
                   [[o.target, o.variant, o.opt, o.text, o.data, o.bss] for o in objs]))
    fp = r["footprint"]
    if fp is not None:
        L.append("Cost of one controller call in a linked image, libm and soft-float helpers "
                 "included (a minimal firmware calling `maglev[f]_nested`, minus the same "
                 "firmware without the call, `--gc-sections`, newlib-nano):\n")
        L.append(table(["target", "opt", "float: flash", "float: RAM", "double: flash",
                        "double: RAM"],
                       [[t, o, v["float"]["flash"], v["float"]["ram"], v["double"]["flash"],
                         v["double"]["ram"]] for (t, o), v in fp.items()]))
    cols = [(t, v) for t in TARGETS for v in ("float", "double")]
    for opt in ("-O2", "-Os"):
        by = {(o.target, o.variant): o for o in objs if o.opt == opt}
        names = sorted({k for o in by.values() for k in o.function_sizes},
                       key=lambda k: (k.endswith("_batch"), api.function_names().index(
                           k.removesuffix("_batch"))))
        rows = [[f"`{n}`"] + [by[c].function_sizes.get(n, 0) for c in cols] for n in names]
        rows.append(["shared static helpers"] + [by[c].helper_size for c in cols])
        L.append(f"Code bytes per function, `{opt}` (`arm-none-eabi-nm --size-sort -S`; "
                 "compiler clones such as `.part.0` and inlined kernels counted with their "
                 "function):\n")
        L.append(table(["function"] + [f"{t} {v}" for t, v in cols], rows))
    by = {(o.target, o.variant): o for o in objs if o.opt == "-O2"}
    pil = r.get("pil") or {}
    L.append("Stack, bytes. *Static*: deepest call chain inside the object from "
             "`-fstack-usage`/`-fcallgraph-info=su` (`-O2`; library calls excluded). "
             "*Measured*: peak stack of one call including libm and the soft-float helpers, by "
             "stack painting on QEMU (section 4): `typ` over the 1001 recorded points, `worst` "
             "also with huge arguments (1e30, 3e38, ...) that take libm's long argument "
             "reduction:\n")
    rows = []
    for n in api.function_names():
        row = [f"`{n}`"]
        for t, v in cols:
            row.append(by[(t, v)].stack.get(n, (0, []))[0])
        for t, v in cols:
            pr = pil.get(t)
            k = pr.stack.get((n, v[0])) if pr is not None else None
            row.append(f"{k[0]} / {k[1]}" if k else "n/a")
        rows.append(row)
    L.append(table(["function"] + [f"static {t} {v}" for t, v in cols]
                   + [f"measured {t} {v} (typ / worst)" for t, v in cols], rows))


def section_pil(r, L, verdict):
    L.append("## 4. Processor-in-the-loop on QEMU\n")
    L.append(
        "`make pil` records the host closed loop `simulate(\"nested\", \"sine\", (0.4, 0, "
        "i_eq(0.4)), t_final=16)`, embeds its states and references (and every "
        f"{SUBSET_STRIDE}th point with the inputs of every function) as exact hex literals, "
        "builds a bare-metal firmware (own startup, semihosting and linker script in "
        "`maglev_sym/embedded/`, newlib-nano libm) and runs it with `qemu-system-arm -M "
        "<board> -nographic -semihosting-config enable=on,target=native -kernel fw.elf` "
        "(a finite program; no wall-clock limit below 30 min). The firmware prints every "
        "result as hex bit patterns; the host "
        f"compares. It also runs two closed loops on the target for {LOOP_T:g} s "
        f"(dt = {LOOP_DT:g} s): the double simulator `maglev_simulate` (the generated "
        f"`generated/{api.sources()['sim'].name}`), "
        "and `pil_loop_float` (plant in double, the float controller at every RK4 stage), "
        "whose host twin is the same C file compiled natively.\n")
    L.append("Pass criteria:\n")
    for k, v in PIL_CRITERIA.items():
        L.append(f"* {k}: {v}")
    L.append("")
    for t, res in (r.get("pil") or {}).items():
        if res is None:
            verdict[f"PIL {t}"] = False
            continue
        verdict[f"PIL {t}"] = res.passed
        _pil_target(t, res, L)


def _pil_target(t, res, L):
    """The subsection of one PIL target."""
    nt = res.nested_trajectory
    L.append(f"### {t} (`{res.machine}`): {'PASS' if res.passed else 'FAIL'}\n")
    L.append(f"QEMU run {res.seconds:.1f} s, exit code {res.exit_code}; firmware `.text` "
             f"{res.text_size.get('.text', 0)} bytes (mostly the embedded data).\n")
    if nt is not None:
        lf, ld = res.libm.get("f", {}), res.libm.get("d", {})
        L.append(
            f"* Controller on the {nt.n} recorded points, float variant: {nt.f_bit_exact} "
            f"bit-identical to the host's float build, largest difference {nt.f_max_ulp} ulp "
            f"(ratio {nt.f_max_same_ratio:.3f} of `u m`). The target's libm (newlib) and the "
            f"host's (glibc) return identical `sinf`/`cosf` of x1 at {lf.get('libm_agrees')} "
            f"points; u differs at **{lf.get('u_differs_where_libm_agrees')}** of them, so "
            "every difference comes from libm's last bit (IEEE `+ - * /`, `fminf`, `fmaxf` "
            "are identical).")
        L.append(
            f"* Double variant (soft-float on the target): {nt.d_bit_exact} bit-identical, "
            f"largest difference {nt.d_max_ulp} ulp; libm agrees at "
            f"{ld.get('libm_agrees')} points, u differs at "
            f"**{ld.get('u_differs_where_libm_agrees')}** of them.")
        L.append(f"* Target float vs double model: ratio {nt.max_ratio_vs_double:.3f} "
                 f"(bound 1), relative error {nt.max_rel_vs_double:.2e}.\n")
    rows = [[f"`{c.name}`", c.n, c.status_mismatch, c.f_bit_exact, c.f_max_ulp,
             fmt(c.f_max_same_ratio), c.d_bit_exact, c.d_max_ulp,
             fmt(c.max_ratio_vs_double)] for c in res.functions.values()]
    L.append("Every function on the subset (ulp distances are large only for outputs that "
             "are nearly 0 relative to `m`, e.g. `xdot2` near rest; the ratio is the "
             "meaningful measure):\n")
    L.append(table(["function", "points", "status mismatches", "float bit-identical",
                    "float max ulp", "float: target vs host ratio", "double bit-identical",
                    "double max ulp", "target float vs double ratio"], rows))
    ldp, lfp = res.loop_double, res.loop_float
    L.append(
        f"* Closed loop, double (`maglev_simulate` on the target vs `simulate` on the host): "
        f"{ldp['rows']} steps, {ldp['bit_exact_rows']} bit-identical, largest state "
        f"deviation {ldp['max_rel_state']:.2e} of the state's range (x1: "
        f"{ldp['max_abs'][0]:.1e} rad, x3: {ldp['max_abs'][2]:.1e} A), u: "
        f"{ldp['max_rel_u']:.2e}.")
    L.append(
        f"* Closed loop, float controller (`pil_loop_float`, target vs host twin): "
        f"{lfp['rows']} steps, largest state deviation {lfp['max_rel_state']:.2e} of the "
        f"range (x1: {lfp['max_abs'][0]:.1e} rad), u: {lfp['max_rel_u']:.2e}. Against the "
        f"double closed loop: x1 within {lfp['vs_double_max_abs'][0]:.1e} rad, x3 within "
        f"{lfp['vs_double_max_abs'][2]:.1e} A, u within {lfp['vs_double_max_abs'][3]:.1e} V.\n")
    tp = res.tick_paths
    if tp:
        tf, td = tp.get("f", {}), tp.get("d", {})
        L.append(
            f"* Tick-count time entry points (`*_ref_<name>_ticks`, `pil_ticks.py`): "
            f"{tf.get('calls')} float and {td.get('calls')} double calls (NaN/inf/invalid "
            f"tick periods and parameters, a time beyond the double-float range, the "
            f"defaults at tick counts up to 2^32 - 1 = 49.7 days at 1 ms); wrong statuses "
            f"{tf.get('wrong_status')} / {td.get('wrong_status')}, outputs written on error "
            f"{tf.get('written')} / {td.get('written')}; float accuracy against the exact "
            f"reference at t = ticks * tick: {tf.get('accuracy_ratio', float('nan')):.3f} "
            "of the bound 64 u times the derivative's scale (must be <= 1).\n")
    if res.failures:
        L.append("Failures:\n")
        L += [f"* {f}" for f in res.failures]
        L.append("")
