"""Render the closed-loop RK4 simulator of a plant into ``generated/`` (as acados does).

The loop -- continuous-time control (controller at every RK4 stage) or a zero-order
hold, voltage limit, logging, metrics, stop reasons -- is emitted from the registries:
one specialised loop per registered controller and reference, the status codes of the
status table, the zero-current monitor from the plant's declared gap and current.
No heap, no global state, no stdio.

Continuous-time control runs on unchecked ``static inline`` kernels printed from
the fused ``stage_<controller>`` and ``ref_<reference>`` FunctionSpecs, split by
CasADi's ``extract_parametric`` into a part that depends on the parameters only
(evaluated once per run) and the per-stage part.  The controller's model parameters
and the simulated plant's are separate symbols; when they are equal (checked once per
run) a *nominal* kernel, built with one set of symbols, lets CSE merge the terms the
controller and the plant share, and when only the inductances are (the usual model
error: a mass or a force constant off) an *exact_l* kernel has the controller's L the
plant's, without the crossing's mismatch term and its flag (:mod:`.sim_kform`).  The
parameter-only factors of each product (and terms of each sum) are grouped first, so
that they are hoisted too (a division by a parameter becomes a multiplication by its
reciprocal); the Bezier reference is printed in Horner form and the sine reference
advanced by angle addition.  The kernels compute the same
expressions as the checked API's in another order: results agree to rounding, not to
the bit (docs/BENCHMARKS.md measures by how much).
The checks of the checked API are made where they can fail: parameters once per run
(the status they give is reported at the first evaluation, as the checked API would),
the state, the reference and the kernel outputs at every stage.  The sampled-data
(zero-order hold) mode calls the checked API.

This module's job: the public :func:`render_simulator` and the simulator's header; it
assembles the C source from :mod:`.sim_kernels` (the stage kernels and parameter
checks; the splitting in :mod:`.sim_split`, the references in :mod:`.sim_refs`),
:mod:`.sim_loop` (per-stage checks, loops, dispatch, entry points) and
:mod:`.sim_templates` (the fixed C text of the loops).
"""

from __future__ import annotations

from ..controllers import controllers
from ..references import REFERENCES
from ..spec.status import BLOWUP
from .c_printer import DOUBLE
from .sim_kernels import (
    Harmonic,
    SplitKernel,
    finite_by_construction,
    harmonic_form,
    render_kernels,
    render_validators,
    split_kernel,
)
from .sim_loop import render_checks, render_entry, render_loops, render_sampled, stage_layout
from .sim_templates import BATCH, CARRY, HELD, LOOP

__all__ = ["render_simulator", "N_METRICS", "METRICS", "SplitKernel", "split_kernel",
           "Harmonic", "harmonic_form", "finite_by_construction", "LOOP", "HELD", "CARRY",
           "BATCH"]

#: the simulator's metrics vector, in order
METRICS = ("final_error", "rms_error", "max_abs_u", "energy", "t_stop")
N_METRICS = len(METRICS)


def _header(plant, banner, ctrls, refs) -> str:
    p, mp, stem = plant.prefix, plant.macro_prefix, plant.file_stem
    H = [banner, f"#ifndef {mp}SIM_H", f"#define {mp}SIM_H", "",
         f"/* Closed-loop simulator of the {plant.title}, generated from the",
         " * registries of plants, controllers and references.",
         " *",
         " * Fixed-step classic RK4; the controller is evaluated at every RK4 stage",
         " * (continuous-time control, as in Section 4 of the paper) or, in sampled-data",
         " * mode, once per hold period and held (zero-order hold), optionally clipped",
         " * to |u| <= u_max. No heap, no global state, no stdio. */",
         "", f'#include "{stem}.h"', "", "/* controller ids (registry order) */"]
    H += [f"#define {mp}CTRL_{c.name.upper()} {i}" for i, c in enumerate(ctrls)]
    H += [f"#define {mp}NCTRL {len(ctrls)}", "", "/* reference ids */"]
    H += [f"#define {mp}REF_{r.name.upper()} {i}" for i, r in enumerate(refs)]
    H += [f"#define {mp}NREFS {len(refs)}", "",
          f"/* Stop reasons: the {mp}OK / {mp}ERR_* / {mp}SIM_* codes of {stem}.h */",
          f"#define {mp}BLOWUP {DOUBLE.lit(BLOWUP)} /* bound on |x2|, |x3| and |u| */",
          "",
          f"/* metrics[{mp}NMETRICS]: " + ", ".join(METRICS) + " */",
          f"#define {mp}NMETRICS {N_METRICS}",
          "",
          "/* Simulate n_steps steps of size dt from x0.",
          f" *   plant_sim:  parameters of the simulated plant   [{mp}NPLANT]",
          f" *   plant_ctrl: parameters the controller believes  [{mp}NPLANT]",
          " *   gains: the controller's gain vector (" + ", ".join(
              f"{c.name} [{mp}N{c.name.upper()}]" for c in ctrls) + ")",
          " *   refp: the reference's parameters (" + ", ".join(
              f"{r.name} [{mp}N{r.name.upper()}]" for r in refs) + ")",
          " *   hold: 0 = controller at every RK4 stage; k >= 1 = ZOH, period k*dt",
          f" *   u_max: voltage limit |u| <= u_max; {mp}NO_LIMIT (+inf) = none; NaN, <= 0 or",
          f" *          subnormal: {mp}ERR_PARAM (at the first evaluation, as a parameter)",
          " * Logs (each may be NULL; else n_steps+1 rows): t, x (NX per row), u at the",
          " * step start, y*, cumulative int u^2 dt (RK4-weighted stage average).",
          " * *n_rows receives the number of rows written (all rows up to the stop).",
          f" * Returns {mp}OK if the run completed, otherwise the stop reason; the",
          " * time of the failing evaluation is metrics[4]. Invalid parameters give the",
          " * status of the checked API at the first evaluation (t = 0). */",
          f"int {p}simulate(int controller, int reference, const double *x0,",
          "                    const double *plant_sim, const double *plant_ctrl,",
          "                    const double *gains, const double *refp, double dt,",
          "                    long n_steps, long hold, double u_max, double *t_log,",
          "                    double *x_log, double *u_log, double *xref_log,",
          "                    double *energy_log, long *n_rows, double *metrics);",
          "",
          "/* n independent runs; each argument array has n rows (x0: NX, plant_*: NPLANT,",
          " * gains and refp: the lengths of the chosen controller and reference,",
          " * metrics: NMETRICS); status[i] is the stop reason.",
          " * Returns the number of runs that did not complete (-1: a NULL pointer). */",
          f"long {p}simulate_batch(long n, int controller, int reference,",
          "                           const double *x0, const double *plant_sim,",
          "                           const double *plant_ctrl, const double *gains,",
          "                           const double *refp, double dt, long n_steps,",
          "                           long hold, double u_max, double *metrics,",
          "                           int *status);",
          "", f"#endif /* {mp}SIM_H */", ""]
    return "\n".join(H)


def render_simulator(plant, specs, dhash) -> dict[str, str]:
    """Render the closed-loop simulator of a plant.

    Parameters
    ----------
    plant : Plant
        The plant (prefixes, file stem, thresholds, state layout).
    specs : list of FunctionSpec
        The plant's FunctionSpecs (with every ``stage_<controller>`` and
        ``ref_<reference>``).
    dhash : str
        The derivation hash printed in the banner.

    Returns
    -------
    dict
        ``{<stem>_sim.h: ..., <stem>_sim.c: ...}``.
    """
    from .banner import BANNER, GENERATOR, ieee_guard

    mp, stem = plant.macro_prefix, plant.file_stem
    h = f"{plant.prefix}sim_"  # helpers of this translation unit (names unique per plant)
    ctrls = list(controllers().values())
    refs = list(REFERENCES.values())
    by_name = {s.name: s for s in specs}
    banner = BANNER.format(gen=GENERATOR, h=dhash)
    from .sim_kform import regular_stage

    # the continuous-time loops integrate k = x_n / G: their stages are the regular form
    stage_specs = [regular_stage(plant, c.name, "general") for c in ctrls]
    lay = stage_layout(stage_specs)

    C = [banner, "#include <float.h>", "#include <math.h>", "#include <stddef.h>",
         "#include <string.h>", "",
         f'#include "{stem}_sim.h"', "",
         *ieee_guard(f"{stem}_sim.c")]
    C += [f"#define {mp}SIM_NO {lay.n_all} /* stage kernel outputs: xdot, u, gap, p, excess, gap_l */", "",
          "/* the per-stage kernels are inlined into the loops (a hint elsewhere) */",
          "#if defined(__GNUC__)",
          f"#define {mp}SIM_INLINE static inline __attribute__((always_inline))", "#else",
          f"#define {mp}SIM_INLINE static inline", "#endif", ""]
    C += render_validators(stage_specs + [by_name[f"ref_{r.name}"] for r in refs], h)
    kern = render_kernels(plant, ctrls, refs, by_name, h)
    C += kern.lines
    C += render_checks(plant, stage_specs, lay, h)
    loops, runs = render_loops(plant, ctrls, refs, kern.harm, lay, h)
    C += loops
    C += render_sampled(plant, ctrls, refs, h)
    C += render_entry(plant, ctrls, refs, by_name, kern, runs, h)
    return {f"{stem}_sim.h": _header(plant, banner, ctrls, refs), f"{stem}_sim.c": "\n".join(C) + "\n"}
