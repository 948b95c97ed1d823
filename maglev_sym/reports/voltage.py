"""Markdown of the nested controller's guaranteed no-clip region (``docs/SWEEPS.md``,
"Voltage limit in the design"), from :class:`maglev_sym.analysis.voltage_region.VoltageRegion`."""

from __future__ import annotations

import numpy as np

from ..analysis.voltage_region import VoltageRegion, linear_closed_loop

__all__ = ["voltage_markdown"]


def voltage_markdown(v: VoltageRegion) -> list[str]:
    """The voltage-limit section: derivation, guaranteed radii, and the closed-loop check."""
    A = linear_closed_loop()
    As = np.array(((A + A.T) / 2).tolist(), dtype=float)
    eig = np.linalg.eigvalsh(As)
    md = ["## Voltage limit in the design: where the nested controller never clips", ""]
    say = md.append
    say("The nested law is u = (y*''' + v - h)/p with v = omega^3 (-q3 - K sat_alpha((q2 + "
        "sat_beta(q1))/K)) (`controllers/nested.py`). The outer saturation bounds the "
        "correction, abs(v + omega^3 q3) <= omega^3 alpha K, so everywhere")
    say("")
    say("    abs(u) <= B(x, t) = (abs(y*''' - h) + omega^3 (abs(q3) + alpha K)) / abs(p).   (B)")
    say("")
    say("In the linear region Lambda = {abs(q1) <= beta, abs(q2 + q1) <= alpha K} neither "
        "saturation is active and, on the exact model without clipping, q' = -omega A q with "
        f"A = {A.tolist()} (derived from the law with its saturations removed, "
        "`analysis.voltage_region.linear_closed_loop`), so V = q^T q / 2 (the paper's (30)) "
        "has V' = -omega q^T A_s q, A_s = (A + A^T)/2 with eigenvalues "
        f"{', '.join(f'{e:g}' for e in eig)}: V' <= -omega {eig[0]:g} q^T q < 0. Hence a "
        "sublevel set {V <= c} = {abs(q) <= rho}, rho = sqrt(2 c), that lies in Lambda, has a "
        "real current, and needs abs(u) <= u_max at every time of the reference is forward "
        "invariant: a run started in it never reaches the limit (the clipped and the "
        "unclipped closed loops coincide) and its error decays. The largest such rho is "
        "found numerically (`analysis.voltage_region.guaranteed_radius`): 200 directions "
        "(Fibonacci lattice) x 32 times of one period x 120 geometric radii (refined by 40 "
        "linear steps), with the bound (B) and with the exact abs(u) of the law (sharper: "
        "(B) charges the full saturation level omega^3 alpha K even where the saturation is "
        "inactive). The largest ball in Lambda has rho = min(beta, alpha K / sqrt 2). "
        f"Scaled row: omega = {v.omega_scaled:g} (the rig rule, `compare.scaled_omega`). "
        "This is a sampled computation, not a proof: the check below tests it.")
    say("")
    say("Check (closed loop, generated C, sine reference, exact model, continuous time, *no* "
        f"limit so that the logged u is the unclipped one): {v.n_check} runs started at "
        "t = 0 on the sphere abs(q) = 0.98 rho (random directions, seed 2026) and "
        f"{v.n_check} on abs(q) = 3 rho (outside); *clip*: runs whose peak abs(u) over the "
        "logged steps (the input at each step start) exceeds u_max; *V max / V(0)*: the "
        "largest ratio along the runs (<= 1: V never grew).")
    say("")
    say("| omega | u_max [V] | peak abs(u) of the reference [V] | rho by (B) | rho exact | "
        "limited by (exact) | inside (B): clip, V max/V(0) | inside (exact): clip, "
        "V max/V(0) | outside 3 rho (exact): clip |")
    say("|---|---|---|---|---|---|---|---|---|")
    for (w, um), c in v.cases.items():
        b, e, ch = c["bound"], c["exact"], c["checks"]

        def cell(key, ch=ch):
            k = ch.get(key)
            if k is None:
                return "-- (empty)"
            return f"{k.clipped}/{k.n}, {k.v_ratio:.3g}"

        def out(key, ch=ch):
            k = ch.get(key)
            return "--" if k is None else f"{k.clipped}/{k.n} (peak {np.nanmax(k.peak_u):.4g} V)"

        say(f"| {w:g} | {um:g} | {e.u_ref_peak:.4g} | {b.rho:.3g} | {e.rho:.3g} | "
            f"{e.limiting} | {cell(('bound', 0.98))} | {cell(('exact', 0.98))} | "
            f"{out(('exact', 3.0))} |")
    say("")
    failed = [(w, um, which, k.clipped, k.n) for (w, um), c in v.cases.items()
              for (which, scale), k in c["checks"].items() if scale < 1 and k.clipped]
    if failed:
        say("**The check fails** for " + "; ".join(
            f"omega = {w:g}, u_max = {um:g} V ({which}: {cl} of {n} runs started inside "
            "exceeded u_max or stopped)" for w, um, which, cl, n in failed)
            + ": the sampled radius is not conservative there (a direction or time between "
            "the samples), so that row's rho is not a guaranteed region.")
        say("")
    say("Reading it: the paper's sine already needs the peak feed-forward voltage of the "
        "table's third column, so at 30 V the margin is a fraction of a volt and the "
        "guaranteed region is a thin neighbourhood of the reference; it grows with u_max. "
        "Where the bound (B) gives no region (omega^3 alpha K / abs(p) alone exceeds the "
        "limit) the exact linear-region value still can. The projections of the omega = 1 "
        "regions onto (x1(0), x3(0)) are drawn on the nested panel of "
        "`figures/sweep_roa.png` (magenta).")
    say("")
    return md
