"""Figures of the sweep analyses (``figures/sweep_*.png``), drawn on :class:`matplotlib.figure.Figure`
(no pyplot, no backend forced).  Each function takes an analysis dataclass and returns the
figure; with ``path`` it also writes it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.attraction import RegionOfAttraction
from ..analysis.robustness import Robustness
from ..analysis.sampled_data import SampledData
from ..analysis.sweeps import CLASSES, PLANT_ERR, T_SINE, TOL_LOOSE, TOL_STRICT, classify
from ..analysis.tracking import tracks_table as tracks
from ..analysis.tracking import window_text
from ..analysis.voltage_region import region_map
from ..controllers import default_gains
from ..files.atomic_io import atomic_savefig
from ..plants import default_plant
from ..studies.experiments import PAPER_X0, equilibrium_current

__all__ = ["LABELS", "COLORS", "SD_CLASSES", "pct", "roa_figure", "robustness_figures",
           "sampled_data_figure", "save", "voltage_overlays"]

LABELS = {"tracked": f"completed, tail RMS e < {TOL_STRICT:g} rad",
          "loose": f"completed, tail RMS e < {TOL_LOOSE:g} rad",
          "large_error": "completed, larger tail error",
          "zero_current": "stopped: zero_current (p = 0)",
          "zero_air_gap": "stopped: zero_air_gap (sin x1 = 0)",
          "no_real_current": "stopped: no_real_current",
          "blowup": "stopped: blowup (|x2|, |x3| or |u| > 1e6)",
          "nonfinite": "stopped: nonfinite", "other": "other"}
COLORS = {"tracked": "#1a9641", "loose": "#a6d96a", "large_error": "#fdae61",
          "zero_current": "#2c7bb6", "zero_air_gap": "#7b3294", "no_real_current": "#8c510a",
          "blowup": "#d7191c", "nonfinite": "#000000", "other": "#bdbdbd"}
SD_CLASSES = ["tracked", "loose", "large_error", "zero_current", "zero_air_gap",
              "no_real_current", "blowup", "nonfinite", "other"]


def pct(k, n) -> str:
    """``k`` of ``n`` as a percentage with one decimal."""
    return f"{100.0 * k / n:.1f} %" if n else "n/a"


def _figure(**kw):
    from matplotlib.figure import Figure

    return Figure(**kw)


def save(fig, path, dpi=110, tight=True):
    """Write ``fig`` to ``path`` atomically (folders created); return ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if tight:
        fig.tight_layout()
    return atomic_savefig(fig, path, dpi=dpi)


def _legend_patches(classes, counts=None):
    from matplotlib.patches import Patch

    return [Patch(color=COLORS[c], label=LABELS[c] + (f" ({counts[c]})" if counts else ""))
            for c in classes]


def _class_map(classes):
    from matplotlib.colors import BoundaryNorm, ListedColormap

    cmap = ListedColormap([COLORS[c] for c in classes])
    return cmap, BoundaryNorm(np.arange(len(classes) + 1) - 0.5, len(classes))


def _gains_label(name: str) -> str:
    g = default_gains(name, default_plant())
    return ", ".join(f"{f}={getattr(g, f):.3g}" for f in g.__dataclass_fields__)


def roa_figure(r: RegionOfAttraction, path=None, overlays=None):
    """Outcome maps over (x1(0), x3(0)), one panel per controller.

    ``overlays``: ``{controller: [fn, ...]}``, each ``fn(ax)`` draws on that controller's
    panel (e.g. the boundary of the guaranteed voltage region, :func:`voltage_overlays`).
    """
    cmap, norm = _class_map(CLASSES)
    n1, n3 = len(r.x1), len(r.x3)
    ctrl = r.controllers
    ncol = min(3, len(ctrl))
    nrow = -(-len(ctrl) // ncol)
    fig = _figure(figsize=(6.2 * ncol, 5.0 * nrow))
    axes = np.atleast_1d(fig.subplots(nrow, ncol, sharey=True, squeeze=False)).reshape(-1)
    xs = np.linspace(-1.0, 1.5, 400)
    ieq = np.array([equilibrium_current(v) for v in xs])
    for k, name in enumerate(ctrl):
        ax = axes[k]
        idx = np.vectorize(CLASSES.index)(r.cls[k])
        ax.pcolormesh(r.x1, r.x3, idx.T, cmap=cmap, norm=norm, shading="nearest")
        ax.plot(xs, ieq, "k--", lw=1.2, label="equilibrium current of x1(0)")
        ax.plot([-0.5, 0.5], [0.5, 0.5], color="w", lw=2.5, label="Fig. 8: x3(0) = 0.5 A")
        ax.plot([PAPER_X0[0]], [PAPER_X0[2]], "*", ms=13, mfc="w", mec="k",
                label="paper's x0 (-0.1, 0, 0.5)")
        for fn in (overlays or {}).get(name, []):
            fn(ax)
        ax.set_title(f"{name} ({_gains_label(name)})", fontsize=9)
        ax.set_xlabel("initial angle $x_1(0)$ [rad]")
        ax.set_ylim(0, 14)
        counts = {c: int(np.count_nonzero(r.cls[k] == c)) for c in CLASSES}
        present = [c for c in CLASSES if counts[c]]
        leg1 = ax.legend(handles=_legend_patches(present, counts), fontsize=6, loc="upper right",
                         framealpha=0.9)
        ax.add_artist(leg1)
        ax.legend(fontsize=6, loc="upper left", framealpha=0.9)
    for ax in axes[len(ctrl):]:
        ax.axis("off")
    for ax in axes[::ncol]:
        ax.set_ylabel("initial current $x_3(0)$ [A]")
    fig.suptitle(f"Region of attraction, sinusoidal reference, x2(0) = 0, {T_SINE:g} s, "
                 f"{n1} x {n3} grid per controller", fontsize=11)
    if path is not None:
        save(fig, path)
    return fig


def voltage_overlays(v) -> dict:
    """``{"nested": [fn(ax)]}``: the projections onto (x1(0), x3(0)) at t = 0 of the
    guaranteed no-clip regions abs(q) <= rho of the paper's nested controller (omega = 1),
    one contour per voltage limit (exact linear-region abs(u)), and a cross at the centre."""
    from matplotlib.lines import Line2D


    x1 = np.linspace(-0.2, 1.2, 561)
    x3 = np.linspace(0.05, 14.0, 559)
    _, shadow = region_map(x1, x3, 1.0)
    cases = [(um, c["exact"].rho) for (w, um), c in v.cases.items()
             if w == 1.0 and c["exact"].rho > 0]
    styles = ["-", "--", ":"]

    def draw(ax):
        handles = []
        for k, (um, rho) in enumerate(cases):
            ax.contour(x1, x3, shadow.T, levels=[rho], colors="m",
                       linestyles=styles[k % len(styles)], linewidths=1.6)
            handles.append(Line2D([], [], color="m", ls=styles[k % len(styles)],
                                  label=f"no clip at {um:g} V guaranteed (rho = {rho:.2g})"))
        ax.plot([0.4], [equilibrium_current(0.4)], "m+", ms=10)
        leg = ax.legend(handles=handles, fontsize=6, loc="lower right", framealpha=0.9,
                        title="projection over x2(0)", title_fontsize=6)
        ax.add_artist(leg)

    return {"nested": [draw]}


def robustness_figures(r: Robustness, folder=None) -> dict:
    """``{file name: Figure}``: success rate vs level, error distributions, one at a time."""
    cfgs, levels, mc, d = r.configs, r.levels, r.mc, r.deltas
    figs = {}
    # success rate vs level
    fig = _figure(figsize=(12, 4.5))
    axes = fig.subplots(1, 2, sharey=True)
    for ax, tol in zip(axes, (TOL_LOOSE, TOL_STRICT)):
        for name, _, _, col, ls in cfgs:
            rate = [100 * tracks(r.mc_res[name, lv], tol).mean() for lv in levels]
            ax.plot([100 * lv for lv in levels], rate, marker="o", color=col, ls=ls, label=name)
        ax.set_xscale("log")
        ax.set_xlabel("uniform relative error on Ce, m, L, R: +/- [%]")
        ax.set_title(f"tracks: completed, RMS e over {window_text('sine')} < {tol:g} rad",
                     fontsize=10)
        ax.grid(True, alpha=0.3, which="both")
    axes[0].set_ylabel(f"runs that track [%] ({mc} plants per point)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Robustness to plant-parameter error, nominal controller, sinusoid", fontsize=11)
    figs["sweep_robustness_rate.png"] = fig
    # distributions of the final error
    show = [lv for lv in (0.02, 0.1) if lv in levels]
    fig = _figure(figsize=(6 * len(show), 4.5))
    axes = fig.subplots(1, len(show), sharey=True, squeeze=False)
    for ax, lv in zip(axes[0], show):
        for name, _, _, col, ls in cfgs:
            t = r.mc_res[name, lv]
            e = np.where(t["status"] == 0, t["tail_rms_error"], np.inf)
            e = np.sort(e)
            ax.step(e, np.arange(1, len(e) + 1) / len(e) * 100, where="post", color=col, ls=ls,
                    label=f"{name} ({pct(np.count_nonzero(t['status'] != 0), len(e))} "
                          "stopped)")
        for tol in (TOL_STRICT, TOL_LOOSE):
            ax.axvline(tol, color="grey", lw=0.8, ls=":")
        ax.set_xscale("log")
        ax.set_xlim(1e-6, 10)
        ax.set_xlabel(f"RMS e over {window_text('sine')} [rad] (stopped runs: not shown, "
                      "curve ends below 100 %)")
        ax.set_title(f"+/-{100 * lv:g} % on Ce, m, L, R (uniform, {mc} plants)", fontsize=10)
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper left")
    axes[0][0].set_ylabel("cumulative share of runs [%]")
    figs["sweep_robustness_error.png"] = fig
    # one at a time
    fig = _figure(figsize=(12, 8))
    axes = fig.subplots(2, 2, sharey=True)
    for ax, p in zip(axes.flat, PLANT_ERR):
        for name, _, _, col, ls in cfgs:
            t = r.oat_res[name, p]
            e = t["tail_rms_error"].copy()
            stop = t["status"] != 0
            e[stop] = np.nan
            ax.plot(100 * d, e, color=col, ls=ls, marker=".", label=name)
            ax.plot(100 * d[stop], np.full(stop.sum(), 5.0), "x", color=col, ms=6)
        ax.set_xscale("symlog", linthresh=0.1)
        ax.set_yscale("log")
        ax.set_ylim(1e-7, 10)
        ax.axhline(TOL_STRICT, color="grey", lw=0.8, ls=":")
        ax.axhline(TOL_LOOSE, color="grey", lw=0.8, ls=":")
        ax.set_title(f"error on {p} only (x at the top: run stopped)", fontsize=10)
        ax.set_xlabel(f"relative error of the plant's {p} [%]")
        ax.grid(True, alpha=0.3, which="both")
    axes[0, 0].set_ylabel(f"RMS e over {window_text('sine')} [rad]")
    axes[1, 0].set_ylabel(f"RMS e over {window_text('sine')} [rad]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("One parameter at a time, nominal controller, sinusoid, 16 s", fontsize=11)
    figs["sweep_robustness_oat.png"] = fig
    if folder is not None:
        for name, f in figs.items():
            save(f, Path(folder) / name)
    return figs


def sampled_data_figure(s: SampledData, path=None):
    """Outcome maps over (Ts, u_max), one row per start/controller, one column per reference."""
    cmap, norm = _class_map(SD_CLASSES)
    Ts, U = s.Ts, s.U
    fig = _figure(figsize=(13, 2.4 * len(s.rows) + 0.8))
    axes = fig.subplots(len(s.rows), 2, squeeze=False)
    for i, (name, _, _, om) in enumerate(s.rows):
        for j, (ref, _) in enumerate(s.refs):
            ax = axes[i, j]
            if (name, ref) not in s.res:
                ax.axis("off")
                continue
            t = s.res[name, ref]
            cls = classify(t["outcome"])
            cls[(t["status"] == 0) & (t["tail_rms_error"] >= TOL_STRICT)
                & (t["tail_rms_error"] < TOL_LOOSE)] = "loose"
            idx = np.vectorize(SD_CLASSES.index)(cls).reshape(len(Ts), len(U))
            ax.pcolormesh(np.arange(len(Ts)), np.arange(len(U)), idx.T, cmap=cmap, norm=norm,
                          shading="nearest")
            step_t = max(1, len(Ts) // 17)
            ax.set_xticks(np.arange(len(Ts))[::step_t])
            ax.set_xticklabels([("cont." if v == 0 else f"{1e3 * v:g}") for v in Ts][::step_t],
                               fontsize=7)
            step_u = max(1, len(U) // 12)
            ax.set_yticks(np.arange(len(U))[::step_u])
            ax.set_yticklabels([("none" if v is None else f"{v:g}") for v in U][::step_u],
                               fontsize=7)
            ax.set_xlabel("sample period Ts [ms] (ZOH)", fontsize=8)
            ax.set_ylabel("voltage limit [V]", fontsize=8)
            om_txt = f", w = {om[ref]:.2f}" if om else ""
            ax.set_title(f"{name}{om_txt} / {ref}", fontsize=9)
    fig.legend(handles=_legend_patches(SD_CLASSES), loc="lower center", ncol=3, fontsize=8)
    fig.suptitle("Sampled-data limits: zero-order hold period x voltage limit (RK4 dt = 1 ms)",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0.06, 1, 0.98))
    if path is not None:
        save(fig, path, dpi=100, tight=False)
    return fig


