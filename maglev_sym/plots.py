"""Figures of closed-loop runs (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["plot_run", "plot_tracking", "plot_states", "plot_input", "plot_energy",
           "plot_many_tracking", "save"]


def _label(run_label, res):
    if res.completed:
        return run_label
    return f"{run_label} [stopped at {res.t_stop:.3g} s: {res.status}]"


def _mark_stop(ax, res, color):
    if not res.completed:
        ax.axvline(res.t_stop, color=color, ls=":", lw=1.2)
        ax.plot([res.t_stop], [ax.get_ylim()[1]], marker="v", color=color, clip_on=False)


def save(fig, path):
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_tracking(runs, path, title, show_error=True):
    """x1 and x1* for each ``(label, result, style)``; tracking error below."""
    fig, axes = plt.subplots(2 if show_error else 1, 1, figsize=(8, 6 if show_error else 4),
                             sharex=True, squeeze=False)
    ax = axes[0, 0]
    longest = max((r for _, r, _ in runs), key=lambda r: len(r.t))  # draw the whole reference
    ax.plot(longest.t, longest.x1_ref, color="k", lw=1.0, ls="--", label="reference $x_1^*$")
    for label, res, style in runs:
        ax.plot(res.t, res.x[:, 0], label=_label(label, res), **style)
    ax.set_ylabel("beam angle $x_1$ [rad]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    for _, res, style in runs:
        _mark_stop(ax, res, style.get("color", "C3"))
    if show_error:
        ax2 = axes[1, 0]
        for _, res, style in runs:
            ax2.plot(res.t, res.x[:, 0] - res.x1_ref, **style)
        ax2.set_ylabel("error $x_1 - x_1^*$ [rad]")
        ax2.grid(True, alpha=0.3)
        for _, res, style in runs:
            _mark_stop(ax2, res, style.get("color", "C3"))
    axes[-1, 0].set_xlabel("time t [s]")
    save(fig, path)


def plot_states(runs, path, title):
    """Angular velocity x2 and current x3."""
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for label, res, style in runs:
        a.plot(res.t, res.x[:, 1], label=_label(label, res), **style)
        b.plot(res.t, res.x[:, 2], **style)
    a.set_ylabel("angular velocity $x_2$ [rad/s]")
    b.set_ylabel("coil current $x_3$ [A]")
    b.set_xlabel("time t [s]")
    a.set_title(title)
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
        for _l, res, style in runs:
            _mark_stop(ax, res, style.get("color", "C3"))
    a.legend(fontsize=8)
    save(fig, path)


def _plot_signal(runs, path, title, signal, ylabel, ylim=None):
    fig, ax = plt.subplots(figsize=(8, 4))
    for label, res, style in runs:
        ax.plot(res.t, signal(res), label=_label(label, res), **style)
    ax.set_ylabel(ylabel)
    ax.set_xlabel("time t [s]")
    ax.set_title(title)
    if ylim:
        ax.set_ylim(*ylim)
    ax.grid(True, alpha=0.3)
    for _l, res, style in runs:
        _mark_stop(ax, res, style.get("color", "C3"))
    ax.legend(fontsize=8)
    save(fig, path)


def plot_input(runs, path, title, ylim=None):
    """Coil voltage u."""
    _plot_signal(runs, path, title, lambda r: r.u, "coil voltage u [V]", ylim)


def plot_energy(runs, path, title):
    """Cumulative input energy index int_0^t u^2 dt."""
    _plot_signal(runs, path, title, lambda r: r.energy, r"$\int_0^t u^2\,d\tau$ [V$^2$ s]")


def plot_many_tracking(runs, path, title):
    """Many runs (e.g. initial angles) with the reference; stopped runs end in an x."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ref = max((r for _, r, _ in runs), key=lambda r: len(r.t))
    for label, res, style in runs:
        line, = ax.plot(res.t, res.x[:, 0], lw=1.0, label=label, **style)
        if not res.completed and len(res.t):
            ax.plot(res.t[-1], res.x[-1, 0], "x", color=line.get_color(), ms=7)
    if len(ref.t):
        ax.plot(ref.t, ref.x1_ref, "k--", lw=1.5, label="reference $x_1^*$")
    ax.set_ylabel("beam angle $x_1$ [rad]")
    ax.set_xlabel("time t [s]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=3, loc="best")
    save(fig, path)


def plot_run(res, path, title=""):
    """One run: angle and reference, current, voltage (the CLI's ``--plot``)."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    axes[0].plot(res.t, res.x1_ref, "k--", lw=1, label="reference $x_1^*$")
    axes[0].plot(res.t, res.x[:, 0], label=_label("$x_1$", res))
    axes[0].set_ylabel("angle [rad]")
    axes[0].legend(fontsize=8)
    axes[0].set_title(title)
    axes[1].plot(res.t, res.x[:, 2], color="C1")
    axes[1].set_ylabel("current $x_3$ [A]")
    axes[2].plot(res.t, res.u, color="C2")
    axes[2].set_ylabel("voltage u [V]")
    axes[2].set_xlabel("time t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        _mark_stop(ax, res, "C3")
    save(fig, path)
