"""Figures of closed-loop runs (PNG).

Importing this module selects no matplotlib backend: figures are
:class:`matplotlib.figure.Figure` objects drawn without pyplot, written by
``Figure.savefig``.  Every ``plot_*`` function returns its figure; ``path=None`` skips the
file, and ``ax=`` (or ``axes=``) draws into existing axes instead of a new figure (the
returned figure is then theirs, not saved unless ``path`` is given).  ``plots.plt`` is
pyplot, imported on first use, for callers that want it.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..files.atomic_io import atomic_savefig

__all__ = ["plot_run", "plot_tracking", "plot_states", "plot_input", "plot_energy",
           "plot_many_tracking", "save", "new_figure", "figure_suffixes"]


def __getattr__(name):  # plots.plt: pyplot on demand (it may pick a backend then, not here)
    if name == "plt":
        import matplotlib.pyplot as plt

        return plt
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def new_figure(nrows=1, ncols=1, figsize=(8, 4), **subplot_kw):
    """A pyplot-free :class:`~matplotlib.figure.Figure` and its axes (``fig.subplots``)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **subplot_kw)


def _label(run_label, res):
    if res.completed:
        return run_label
    return f"{run_label} [stopped at {res.t_stop:.3g} s: {res.status}]"


def _mark_stop(ax, res, color):
    if not res.completed:
        ax.axvline(res.t_stop, color=color, ls=":", lw=1.2)
        ax.plot([res.t_stop], [ax.get_ylim()[1]], marker="v", color=color, clip_on=False)


def figure_suffixes() -> tuple[str, ...]:
    """The file extensions a figure can be saved as (``".png"``, ``".pdf"``, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(f".{k}" for k in FigureCanvasBase.get_supported_filetypes())


def save(fig, path):
    """Write ``fig`` (format from the suffix: PNG, PDF, SVG...; folders created, tight
    layout, 110 dpi) atomically; return ``fig``.

    A pyplot-managed figure is closed afterwards (a plain Figure needs no closing).

    Raises
    ------
    maglev_sym.files.atomic_io.OutputPathError
        An unsupported extension (checked before anything is written).
    """
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close(fig)
    return fig


def _finish(fig, path, own):
    if path is not None:
        save(fig, path)
    elif own:
        fig.tight_layout()
    return fig


def plot_tracking(runs, path=None, title="", show_error=True, *, axes=None):
    """x1 and x1* for each ``(label, result, style)``; tracking error below.

    ``axes``: existing axes, one (``show_error=False``) or two (angle, error).
    """
    own = axes is None
    if own:
        fig, axes = new_figure(2 if show_error else 1, 1, figsize=(8, 6 if show_error else 4),
                               sharex=True, squeeze=False)
    else:
        import numpy as np

        axes = np.asarray(axes, dtype=object).reshape(-1, 1)
        fig = axes[0, 0].figure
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
    return _finish(fig, path, own)


def plot_states(runs, path=None, title="", *, axes=None):
    """Angular velocity x2 and current x3 (``axes``: two existing axes)."""
    own = axes is None
    if own:
        fig, axes = new_figure(2, 1, figsize=(8, 6), sharex=True)
    a, b = axes
    fig = a.figure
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
    return _finish(fig, path, own)


def _plot_signal(runs, path, title, signal, ylabel, ylim=None, ax=None):
    own = ax is None
    if own:
        fig, ax = new_figure(figsize=(8, 4))
    fig = ax.figure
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
    return _finish(fig, path, own)


def plot_input(runs, path=None, title="", ylim=None, *, ax=None):
    """Coil voltage u."""
    return _plot_signal(runs, path, title, lambda r: r.u, "coil voltage u [V]", ylim, ax)


def plot_energy(runs, path=None, title="", *, ax=None):
    """Cumulative input energy index int_0^t u^2 dt."""
    return _plot_signal(runs, path, title, lambda r: r.energy,
                        r"$\int_0^t u^2\,d\tau$ [V$^2$ s]", ax=ax)


def plot_many_tracking(runs, path=None, title="", *, ax=None):
    """Many runs (e.g. initial angles) with the reference; stopped runs end in an x."""
    own = ax is None
    if own:
        fig, ax = new_figure(figsize=(8, 4.5))
    fig = ax.figure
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
    return _finish(fig, path, own)


def plot_run(res, path=None, title="", *, axes=None):
    """One run: angle and reference, current, voltage (the CLI's ``--plot``; ``axes``: three)."""
    own = axes is None
    if own:
        fig, axes = new_figure(3, 1, figsize=(8, 7.5), sharex=True)
    fig = axes[0].figure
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
    return _finish(fig, path, own)
