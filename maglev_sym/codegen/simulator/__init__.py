"""Render the closed-loop RK4 simulator of a plant into ``generated/`` (as acados does).

The loop -- continuous-time control (controller at every RK4 stage) or a zero-order
hold, voltage limit, logging, metrics, stop reasons -- is emitted from the registries:
one loop body per shape, instantiated per controller and model, the status codes of the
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
plant's, without the crossing's mismatch term and its flag (:mod:`.stages`).  The
parameter-only factors of each product (and terms of each sum) are grouped first, so
that they are hoisted too (a division by a parameter becomes a multiplication by its
reciprocal); the Bezier reference is printed in Horner form and the sine reference
advanced by angle addition.  The kernels compute the same expressions as the checked
API's in another order: results agree to rounding, not to the bit (docs/BENCHMARKS.md
measures by how much).  The checks of the checked API are made where they can fail:
parameters once per run (the status they give is reported at the first evaluation, as
the checked API would), the state, the reference and the kernel outputs at every stage.
The sampled-data (zero-order hold) mode calls the checked API.

The C text that does not depend on the plant's derivation is kept in template files
(``maglev_sym/codegen/templates/sim*.in``, :mod:`.template`): the continuous-time loop
body (one always-inline function of the controller's stage kernel, its checks and its
number of states, instantiated once per controller and model, the reference chosen at
run time), the zero-order-hold loop, the entry points and the header.

Modules: this one assembles the files (:func:`render_simulator`); :mod:`.stages` derives
the regular-form stages, :mod:`.split` splits kernels into their parameter-only and
per-call parts, :mod:`.refs` prints the references, :mod:`.kernels` the stages and the
parameter checks, :mod:`.checks` the per-stage checks, :mod:`.loop` the continuous-time
loop and its instantiations, :mod:`.entry` the entry points and the sampled-data loop.
"""

from __future__ import annotations

from ...controllers import controllers
from ...references import REFERENCES
from ...spec.status import BLOWUP
from ..c_printer import DOUBLE
from .checks import render_checks, stage_layout
from .entry import render_entry, render_sampled
from .kernels import render_kernels, render_validators
from .loop import render_loop, render_ref_dispatch, render_runs
from .stages import regular_stage
from .template import fill

__all__ = ["render_simulator", "N_METRICS", "METRICS"]

#: the simulator's metrics vector, in order
METRICS = ("final_error", "rms_error", "max_abs_u", "energy", "t_stop")
N_METRICS = len(METRICS)


def _header(plant, banner: str, ctrls, refs) -> str:
    """The simulator's header (``templates/sim.h.in``)."""
    mp = plant.macro_prefix
    subs = {
        "BANNER": banner, "MP": mp, "P": plant.prefix, "STEM": plant.file_stem,
        "TITLE": plant.title, "NCTRL": len(ctrls), "NREFS": len(refs),
        "CTRL_IDS": "\n".join(f"#define {mp}CTRL_{c.name.upper()} {i}" for i, c in enumerate(ctrls)),
        "REF_IDS": "\n".join(f"#define {mp}REF_{r.name.upper()} {i}" for i, r in enumerate(refs)),
        "BLOWUP": DOUBLE.lit(BLOWUP), "METRICS": ", ".join(METRICS), "NMETRICS": N_METRICS,
        "GAINS": ", ".join(f"{c.name} [{mp}N{c.name.upper()}]" for c in ctrls),
        "REFPS": ", ".join(f"{r.name} [{mp}N{r.name.upper()}]" for r in refs)}
    return "\n".join(fill("sim.h.in", subs)) + "\n"


def render_simulator(plant, specs, banner: str, guard: list[str]) -> dict[str, str]:
    """Render the closed-loop simulator of a plant.

    Parameters
    ----------
    plant : Plant
        The plant (prefixes, file stem, thresholds, state layout).
    specs : list of FunctionSpec
        The plant's FunctionSpecs (with every ``stage_<controller>`` and
        ``ref_<reference>``).
    banner : str
        The do-not-edit banner of the generated files (with the derivation hash).
    guard : list of str
        C lines that refuse a fast-math build of the source.

    Returns
    -------
    dict
        ``{<stem>_sim.h: ..., <stem>_sim.c: ...}``.
    """
    mp, stem = plant.macro_prefix, plant.file_stem
    h = f"{plant.prefix}sim_"  # helpers of this translation unit (names unique per plant)
    ctrls = list(controllers().values())
    refs = list(REFERENCES.values())
    by_name = {s.name: s for s in specs}
    # the continuous-time loops integrate k = x_n / G: their stages are the regular form
    stage_specs = [regular_stage(plant, c.name, "general") for c in ctrls]
    lay = stage_layout(stage_specs)
    nz = max(len(c.states) for c in ctrls)
    C = [banner, "#include <float.h>", "#include <math.h>", "#include <stddef.h>",
         "#include <string.h>", "", f'#include "{stem}_sim.h"', "", *guard,
         f"#define {mp}SIM_NO {lay.n_all} /* stage kernel outputs: xdot, u, gap, p, excess, gap_l */",
         f"#define {mp}SIM_NZ {nz} /* the most states of a controller (z' precede u) */", "",
         "/* the per-stage kernels are inlined into the loops (a hint elsewhere) */",
         "#if defined(__GNUC__)",
         f"#define {mp}SIM_INLINE static inline __attribute__((always_inline))", "#else",
         f"#define {mp}SIM_INLINE static inline", "#endif", ""]
    C += render_validators(stage_specs + [by_name[f"ref_{r.name}"] for r in refs], h)
    kern = render_kernels(plant, ctrls, refs, by_name, h)
    C += kern.lines
    checks = render_checks(plant, ctrls, stage_specs, h)
    C += checks.lines
    C += render_ref_dispatch(plant, refs, kern.harm, h)
    C += render_loop(plant, lay, nz, h)
    C += render_runs(plant, ctrls, stage_specs, lay, checks.names, h)
    C += render_sampled(plant, ctrls, refs, h)
    C += render_entry(plant, ctrls, refs, by_name, kern, h)
    return {f"{stem}_sim.h": _header(plant, banner, ctrls, refs),
            f"{stem}_sim.c": "\n".join(C) + "\n"}
