"""Assemble the simulator's files of a plant (see the package docstring)."""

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
