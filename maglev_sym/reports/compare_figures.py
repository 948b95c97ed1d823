"""Figures of the controller comparison (``figures/compare_*.png``): the summary bars,
the nominal tracking error and input, and the worst tail RMS over the +-5 % set."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis import compare as C
from ..files.atomic_io import atomic_savefig
from .plots import new_figure

__all__ = ["FIGURES", "figures", "ts_label"]

FIGURES = ("compare_summary.png", "compare_tracking.png", "compare_input.png",
           "compare_robustness.png")


def ts_label(ts) -> str:
    """``continuous`` or ``ZOH 2 ms``."""
    return "continuous" if ts is None else f"ZOH {ts * 1e3:g} ms"


# ---------------------------------------------------------------- figures
def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    return atomic_savefig(fig, path, dpi=110)


def _styles(rows):
    import matplotlib

    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    n = len(colors)
    # a row that reuses a colour (more rows than colours) gets the next line style, so no
    # two rows look alike
    dashes = ("-", "--", "-.", ":")
    return {row.label: (colors[i % n], dashes[(i % 2 + i // n) % len(dashes)])
            for i, row in enumerate(rows)}, colors


def _worst_bars(ax, rows, worst_of, colors, title, medians=False):
    """Grouped log bars: per controller and Ts the worst tail RMS (1 and hatched: a failure);
    ``medians``: a black dot at the median tail RMS of the completed runs."""
    width = 0.8 / len(C.SAMPLE_PERIODS)
    x = np.arange(len(rows))
    for j, ts in enumerate(C.SAMPLE_PERIODS):
        cases = [worst_of(row, ts) for row in rows]
        stopped = [any(r["tail_rms"] is None for r in cs) for cs in cases]
        worst = [1.0 if s else max(r["tail_rms"] for r in cs) for cs, s in zip(cases, stopped)]
        off = (j - (len(C.SAMPLE_PERIODS) - 1) / 2) * width
        bars = ax.bar(x + off, worst, width, label=ts_label(ts), color=colors[j], log=True)
        for b, s in zip(bars, stopped):
            if s:
                b.set_hatch("xx")
                b.set_edgecolor("k")
        if medians:
            med = [np.median([r["tail_rms"] for r in cs if r["tail_rms"] is not None] or [np.nan])
                   for cs in cases]
            ax.plot(x + off, med, "o", color="k", ms=4,
                    label="median (completed runs)" if j == 0 else None)
    ax.axhline(C.TARGET, color="k", ls=":", lw=1, label="target 1e-3 rad")
    ax.set_xticks(x)
    # rotated and anchored at the tick (as the summary figure): with eleven rows, wrapped
    # horizontal labels ran into each other
    ax.set_xticklabels([r.label for r in rows], fontsize=8, rotation=25, ha="right",
                       rotation_mode="anchor")
    ax.set_ylabel("worst tail RMS error [rad]")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))


def _summary_figure(c, path: Path) -> Path:
    s = C.summary(c)
    labels = [r.label for r in c.rows]
    fig, axes = new_figure(2, 3, figsize=(14, 7.5))
    panels = [
        ("tracking: tail RMS error [rad]\n(exact model, continuous)",
         [s[k]["tail_rms"] for k in labels], True, C.TARGET),
        ("peak |u| [V] (exact model, continuous)", [s[k]["peak_u"] for k in labels], False,
         C.U_MAX),
        ("integral of u^2 [V^2 s]\n(RK4-weighted stages)", [s[k]["energy"] for k in labels],
         False, None),
        (f"region of attraction area [rad A]\n({c.roa_grid[0]} x {c.roa_grid[1]} grid)",
         [s[k]["roa"] for k in labels], False, None),
        ("+-5 % set: worst tail RMS [rad]\n(hatched at 1: some run failed)",
         [1.0 if s[k]["n_failed"] else s[k]["worst"] for k in labels], True, C.TARGET),
        ("+-5 % set: share meeting 1e-3 rad [%]",
         [100.0 * s[k]["meets"] / s[k]["n_set"] for k in labels], False, None),
    ]
    for ax, (title, vals, log, line) in zip(axes.flat, panels):
        v = [np.nan if x is None else x for x in vals]
        bars = ax.bar(np.arange(len(labels)), v, color="C0", log=log)
        if "hatched" in title:
            for b, k in zip(bars, labels):
                if s[k]["n_failed"]:
                    b.set_hatch("xx")
                    b.set_edgecolor("k")
        if line is not None:
            ax.axhline(line, color="k", ls=":", lw=1)
        ax.set_title(title, fontsize=9)
        ax.set_xticks(np.arange(len(labels)))
        ax.set_xticklabels(labels, fontsize=7, rotation=25, ha="right")
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle("Controllers compared: sine reference from the equilibrium current, 16 s "
                 "(dotted: target 1e-3 rad, limit 30 V)", fontsize=11)
    return _save(fig, path)


def figures(c, fig_dir: Path) -> list[Path]:
    """Write the comparison's figures into ``fig_dir``; return their paths."""
    fig_dir = Path(fig_dir)
    styles, colors = _styles(c.rows)
    paths = [_summary_figure(c, fig_dir / FIGURES[0])]

    fig, axes = new_figure(2, 1, figsize=(9, 7), sharex=True)
    for row in c.rows:
        res = c.nominal[row.label]["result"]
        col, ls = styles[row.label]
        e = res.x[:, 0] - res.x1_ref
        axes[0].plot(res.t, e, color=col, ls=ls, lw=1.2, label=row.label)
        axes[1].semilogy(res.t, np.maximum(np.abs(e), 1e-12), color=col, ls=ls, lw=1.0)
    axes[0].set_ylabel("x1 - x1* [rad]")
    axes[0].legend(fontsize=8, ncol=2, loc="upper right")
    axes[0].set_title("Tracking error, sine reference from the equilibrium current "
                      "(exact model, continuous time)")
    axes[1].axhline(C.TARGET, color="k", lw=0.8, ls=":")
    axes[1].set_ylabel("|x1 - x1*| [rad]")
    axes[1].set_xlabel("t [s]")
    axes[1].set_ylim(1e-10, 1)
    paths.append(_save(fig, fig_dir / FIGURES[1]))

    fig, axes = new_figure(2, 1, figsize=(9, 7))
    for row in c.rows:
        res = c.nominal[row.label]["result"]
        col, ls = styles[row.label]
        axes[0].plot(res.t, res.u, color=col, ls=ls, lw=1.0, label=row.label)
        early = res.t <= 0.5
        axes[1].plot(res.t[early], res.u[early], color=col, ls=ls, lw=1.0)
    axes[0].set_ylabel("u [V]")
    axes[0].legend(fontsize=8, ncol=2, loc="upper right")
    axes[0].set_title("Input voltage (exact model, continuous time, no limit)")
    axes[1].set_ylabel("u [V], first 0.5 s")
    axes[1].set_xlabel("t [s]")
    paths.append(_save(fig, fig_dir / FIGURES[2]))

    n_rand = len(c.errors)
    fig, axes = new_figure(2 if n_rand else 1, 1, figsize=(11, 9 if n_rand else 5),
                           squeeze=False)
    _worst_bars(axes[0, 0], c.rows,
                lambda row, ts: [v for (_, _, t), v in c.robust[row.label].items() if t == ts],
                colors, "Worst tail RMS over the model errors +-5 % on Ce, m, R, L (one at a "
                "time) and the exact model, |u| <= 30 V\n(hatched at 1: some run stopped or "
                "crossed sin x1 = 0)")
    if n_rand:
        _worst_bars(axes[1, 0], c.rows, lambda row, ts: c.rand[row.label][ts], colors,
                    f"Worst tail RMS over {n_rand} random combinations (all four errors in "
                    "+-5 %), |u| <= 30 V\n(hatched at 1: some run stopped or crossed sin x1 = 0)",
                    medians=True)
    paths.append(_save(fig, fig_dir / FIGURES[3]))
    return paths
