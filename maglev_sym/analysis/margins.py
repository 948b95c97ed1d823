"""Robustness as numbers: the margins of each linearised loop, and one sample of delay.

For every registered controller on every registered plant, at the equilibria of
:func:`maglev_sym.analysis.loop.operating_points` (the centre of the plant's sine and its
extremes), the loop cut at the plant input (:func:`maglev_sym.analysis.loop.linearise`,
its sign convention: L(s) is the return ratio, the closed loop is 1 + L) gives:

* **gain margins**: the factors k_down < 1 < k_up by which L can be scaled before the
  closed loop loses stability (0 and inf: none).  The candidates are the k = -1 / L(jw)
  where L(jw) is real and negative (and w = 0); between two candidates stability cannot
  change, so each interval is classified by the eigenvalues of A_L - k B_L C_L at one
  point of it (an open loop with unstable poles has a k_down > 0);
* **phase margin**: min over the gain crossovers |L(jw_c)| = 1 of 180 deg - |arg L(jw_c)|;
* **delay margin**: the smallest delay tau with 1 + L(jw) e^(-jw tau) = 0, min over the
  crossovers of ((arg L(jw_c) + 180 deg) mod 360 deg) / w_c (the phase margin divided by
  w_c where the crossover's phase is negative);
* **sensitivity peak** Ms = max_w |1 / (1 + L(jw))|;
* **noise-to-input gain**: the peak over w of |(u / n)(jw)|, n a noise added to the
  measured flat output x1 (V per unit of x1), and its high-frequency limit du/dx1.  Every
  law here feeds x1 through (du/dx1 != 0), so the H2 norm of u / n is infinite: white
  noise on x1 reaches u unfiltered; the peak is the number reported.

The frequencies: a log grid of :data:`PER_DECADE` points per decade from 1e-3 times the
smallest to 1e3 times the largest magnitude of the open- and closed-loop poles; every
crossover and crossing is refined by bisection, every peak by golden-section search
(numpy only).

One sample of delay (:func:`delay_runs`): the firmware loop of ``simulate(...,
backend="firmware")`` (x1 and x3 measured, the observer's rate), zero-order hold 5 ms,
abs(u) <= 30 V, on the plant's default sine from the equilibrium at its start, with and
without one sample of measurement delay (``SensorModel(delay=1)``); the tail RMS error of
:mod:`.tracking`.  Written by ``maglev-sym margins`` (docs/MARGINS.md) and, for the
comparison's rows, ``maglev-sym compare`` (docs/CONTROLLERS.md).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..controllers import controllers, get_controller
from ..plants import get_plant, plants
from ..runtime.sensor import SensorModel
from ..runtime.simulation import simulate
from .loop import Loop, NotLinearisableError, OperatingPoint, linearise, operating_points
from .tracking import HORIZON, tail_rms

__all__ = ["Margins", "Entry", "margins", "frequency_grid", "entry", "table", "PER_DECADE",
           "DELAY_SETTING", "delay_kwargs", "delay_runs", "DELAYS", "Study", "run_all"]

#: grid points per decade of the frequency sweep
PER_DECADE = 400
#: the one-sample-delay runs: zero-order hold 5 ms, abs(u) <= 30 V, the firmware loop
DELAY_SETTING = {"sample_period": 5e-3, "u_max": 30.0, "backend": "firmware"}
#: the delays compared, samples
DELAYS = (0, 1)
_ITER = 80


@dataclass(frozen=True)
class Margins:
    """The robustness numbers of one linearised loop (see the module docstring).

    Attributes
    ----------
    gain_down, gain_up : float
        Loop-gain factors at which stability is lost (0 / inf: none).
    phase : float
        Phase margin, deg (inf: no gain crossover).
    crossover : float
        The gain crossover of the delay margin, rad/s (nan: none).
    delay : float
        Delay margin, s (inf: no gain crossover).
    ms, ms_w : float
        Sensitivity peak and its frequency, rad/s (inf: the supremum is the limit 1 at high
        frequency).
    noise_peak, noise_w, noise_hf : float
        Peak of abs(u / n) [V per unit of x1], its frequency (inf: the supremum is the
        high-frequency limit), and that limit, abs(du/dx1).
    poles : tuple of complex
        The closed-loop poles (:attr:`Loop.poles <maglev_sym.analysis.loop.Loop.poles>`).
    """

    gain_down: float
    gain_up: float
    phase: float
    crossover: float
    delay: float
    ms: float
    ms_w: float
    noise_peak: float
    noise_w: float
    noise_hf: float
    poles: tuple


def frequency_grid(loop: Loop, per_decade: int = PER_DECADE) -> np.ndarray:
    """The log grid of the sweep, rad/s (see the module docstring)."""
    AL, _, _ = loop.open_loop
    mags = np.abs(np.concatenate([np.linalg.eigvals(AL), np.linalg.eigvals(loop.closed_loop())]))
    mags = mags[mags > 1e-9]
    lo, hi = np.log10(mags.min()) - 3.0, np.log10(mags.max()) + 3.0
    return np.logspace(lo, hi, int(math.ceil((hi - lo) * per_decade)) + 1)


def _bisect(fn, a: float, b: float) -> float:
    """A root of ``fn`` in [a, b] (log10 frequencies, fn(a) fn(b) <= 0)."""
    fa = fn(a)
    for _ in range(_ITER):
        m = 0.5 * (a + b)
        fm = fn(m)
        if (fm <= 0) == (fa <= 0):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


def _peak(fn, a: float, b: float) -> tuple[float, float]:
    """(argmax, max) of ``fn`` on [a, b] by golden-section search."""
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = fn(c), fn(d)
    for _ in range(_ITER):
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = fn(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = fn(d)
    return (c, fc) if fc >= fd else (d, fd)


def _sign_changes(v: np.ndarray) -> np.ndarray:
    return np.flatnonzero(np.signbit(v[:-1]) != np.signbit(v[1:]))


def _refined_peak(fn, lw: np.ndarray, vals: np.ndarray, limit: float) -> tuple[float, float]:
    """(w, max) of abs(response) over the grid (``vals`` = abs of it at ``lw``), refined by
    ``fn(log10 w)``; w = 0 (``fn(-inf)``) included; w = inf where the supremum is the
    high-frequency ``limit``."""
    i = int(np.argmax(vals))
    x, v = _peak(fn, lw[max(i - 1, 0)], lw[min(i + 1, len(lw) - 1)])
    best = (10.0 ** x, v) if v >= vals[i] else (10.0 ** lw[i], float(vals[i]))
    dc = fn(-math.inf)
    best = (0.0, dc) if dc > best[1] else best
    return (math.inf, limit) if best[1] <= limit * (1.0 + 1e-9) else best


def _stable(loop: Loop, k: float) -> bool:
    return bool(np.all(np.linalg.eigvals(loop.closed_loop(k)).real < 0))


def _gain_margins(loop: Loop, lw: np.ndarray, Lw: np.ndarray) -> tuple[float, float]:
    def im(x):
        return float(loop.L([10.0 ** x])[0].imag)

    ks = []
    for i in _sign_changes(Lw.imag):
        L0 = loop.L([10.0 ** _bisect(im, lw[i], lw[i + 1])])[0]
        if np.isfinite(L0) and L0.real < 0 and abs(L0) < 1e12:  # not a pole on jw
            ks.append(-1.0 / L0.real)
    AL, BL, CL = loop.open_loop
    if abs(np.linalg.det(AL)) > 1e-12 * max(1.0, np.abs(AL).max()) ** AL.shape[0]:
        L0 = float((CL @ np.linalg.solve(-AL, BL))[0, 0])  # L(0), real
        if L0 < 0:
            ks.append(-1.0 / L0)
    ks = sorted(k for k in ks if k > 0 and abs(k - 1.0) > 1e-12)
    edges = [0.0] + ks + [math.inf]

    def probe(a, b):  # one loop gain inside (a, b); 1 in its own interval
        return 1.0 if a < 1.0 < b else (b / 2.0 if a == 0.0 else (
            2.0 * a if b == math.inf else math.sqrt(a * b)))

    ok = [_stable(loop, probe(a, b)) for a, b in zip(edges[:-1], edges[1:])]
    here = next(i for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])) if a < 1.0 < b)
    if not ok[here]:
        raise ValueError(f"{loop.controller} on {loop.plant} at y = {loop.point.y:g}: the "
                         "linearised closed loop is unstable")
    up = next((edges[i] for i in range(here + 1, len(ok)) if not ok[i]), math.inf)
    down = next((edges[i + 1] for i in range(here - 1, -1, -1) if not ok[i]), 0.0)
    return down, up


def _phase_delay(loop: Loop, lw: np.ndarray, Lw: np.ndarray) -> tuple[float, float, float]:
    def mag(x):
        return float(np.log(abs(loop.L([10.0 ** x])[0])))

    best = (math.inf, math.inf, math.nan)  # (phase, delay, crossover)
    for i in _sign_changes(np.log(np.abs(Lw))):
        wc = 10.0 ** _bisect(mag, lw[i], lw[i + 1])
        phi = float(np.angle(loop.L([wc])[0]))
        pm = 180.0 - abs(math.degrees(phi))
        dm = ((phi + math.pi) % (2.0 * math.pi)) / wc
        best = (min(best[0], pm), *((dm, wc) if dm < best[1] else best[1:]))
    return best


def margins(loop: Loop) -> Margins:
    """The margins, sensitivity peak and noise-to-input gain of ``loop``.

    Raises
    ------
    ValueError
        If the linearised closed loop is unstable (no margin is defined).
    """
    w = frequency_grid(loop)
    lw = np.log10(w)
    Lw = loop.L(w)
    down, up = _gain_margins(loop, lw, Lw)
    phase, delay, wc = _phase_delay(loop, lw, Lw)
    hf = abs(float(loop.Kx[0, 0]))
    ms_w, ms = _refined_peak(lambda x: float(abs(loop.S([10.0 ** x])[0])), lw,
                             np.abs(loop.S(w)), 1.0)
    nw, npk = _refined_peak(lambda x: float(abs(loop.noise_to_input([10.0 ** x])[0])), lw,
                            np.abs(loop.noise_to_input(w)), hf)
    return Margins(down, up, phase, wc, delay, ms, ms_w, npk, nw, hf, loop.poles)


@dataclass(frozen=True)
class Entry:
    """One line of the table: the margins, or why there are none (``reason``)."""

    controller: str
    plant: str
    point: OperatingPoint
    margins: Margins | None
    reason: str = ""
    loop: Loop | None = None


def entry(controller, plant=None, point=None, gains=None) -> Entry:
    """:func:`margins` of one loop, or the reason it has none (not linearisable or an
    unstable linearisation) in ``reason``."""
    c, pl = get_controller(controller), get_plant(plant)
    point = operating_points(pl)[0] if point is None else point
    try:
        lp = linearise(c, pl, point, gains)
    except NotLinearisableError as exc:
        return Entry(c.name, pl.name, point, None, f"not linearisable: {exc.short}")
    try:
        return Entry(c.name, pl.name, lp.point, margins(lp), "", lp)
    except ValueError as exc:
        return Entry(c.name, pl.name, lp.point, None, str(exc).split(": ", 1)[-1], lp)


def table(plant_names=None, controller_names=None) -> list[Entry]:
    """:func:`entry` of every registered controller on every registered plant at each of its
    :func:`~maglev_sym.analysis.loop.operating_points` (plants, then controllers, in
    registry order)."""
    out = []
    for pn in plant_names or plants():
        for cn in controller_names or controllers():
            out += [entry(cn, pn, pt) for pt in operating_points(pn)]
    return out


# ---------------------------------------------------------------- one sample of delay
def delay_kwargs(delay: int) -> dict:
    """``simulate`` keywords of the firmware run with ``delay`` samples of delay."""
    return {**DELAY_SETTING, "sensor": SensorModel(delay=int(delay))}


def _crossed(res, plant) -> bool:
    """The run went through the plant's zero air gap (gap(x) <= 0 at a logged step)."""
    gap = sp.lambdify(plant.state_symbols, plant.gap, modules="numpy")
    return bool(np.any(np.asarray(gap(*res.x.T), dtype=float) <= 0.0))


def delay_runs(controller, plant=None, gains=None) -> dict:
    """``{delay: {"status", "t_stop", "tail_rms"}}`` of the firmware runs of
    :data:`DELAY_SETTING` on the plant's default sine for each of :data:`DELAYS`
    (``tail_rms`` None: the run stopped or went through the zero air gap)."""
    pl = get_plant(plant)
    out = {}
    for d in DELAYS:
        res = simulate(get_controller(controller).name, "sine", plant=pl, gains=gains,
                       t_final=HORIZON["sine"], **delay_kwargs(d))
        bad = not res.completed or _crossed(res, pl)
        out[d] = {"status": "crossed the zero gap" if res.completed and bad else res.status,
                  "t_stop": float(res.t_stop), "tail_rms": None if bad else tail_rms(res, "sine")}
    return out


@dataclass
class Study:
    """Everything docs/MARGINS.md shows (see :func:`run_all`)."""

    entries: list
    delay: dict  # (plant, controller) -> delay_runs()
    elapsed: dict


def run_all(progress=print) -> Study:
    """:func:`table` and the :func:`delay_runs` of every controller on every plant."""
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0]
    entries = table()
    t1 = time.perf_counter()
    progress(f"margins: {len(entries)} linearised loops {t1 - t0:.1f} s")
    delay = {(pn, cn): delay_runs(cn, pn) for pn in plants() for cn in controllers()}
    t2 = time.perf_counter()
    progress(f"margins: {2 * len(delay)} firmware runs {t2 - t1:.1f} s")
    return Study(entries, delay, {"loops": t1 - t0, "delay": t2 - t1, "total": t2 - t0,
                                  "load": (load0, os.getloadavg()[0])})
