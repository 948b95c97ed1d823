"""Every plausible reading of what Section 4 leaves ambiguous, simulated.

The paper prints Ce with a garbled power of ten (``x ^-6``, the base is missing,
and with these units eq. (1) is not dimensionally an angular acceleration: see
docs/ERRATA.md), ``x3(0) = 0.5 (A)`` and, for Fig. 8, ``x1(0) = [-0.5, 0.5]``.  Each
:class:`Reading` fixes one interpretation (its assumption is stated); :func:`assess`
runs the Section 4 scenarios under it and says, criterion by criterion, whether the
figures' qualitative claims are reproduced.  Runs that stop are reported by their stop
reason and time only: their metrics depend on where the run stopped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..analysis.tracking import tracks_at_end
from ..paper.printed import SECTION4
from ..runtime.bindings import load_library
from ..runtime.parameters import PlantParams
from ..runtime.simulation import SimulationResult, simulate
from ..symbolic.equilibrium import equilibrium_current

__all__ = ["Reading", "READINGS", "ReadingResult", "assess", "assess_all", "markdown",
           "unit_note"]

T_BEZIER, T_SINE = 10.0, 16.0
_CE = SECTION4["Ce"]  # the printed value, as the toolkit reads it
#: "tracks", qualitatively (the figures' resolution): |e| below this at the end
QUALITATIVE_TOL = 1e-2
FIG8_ANGLES = tuple(np.round(np.linspace(-0.5, 0.5, 11), 10))


@dataclass(frozen=True)
class Reading:
    """One interpretation of the ambiguous Section 4 data.

    ``ce_factor`` multiplies the printed Ce (read with a base of 10), or names
    the length parameter that multiplies it;
    ``x3_mode`` is ``"current"`` (0.5 is x3 in A) or ``"flat"`` (0.5 is F3 = x1'' in
    rad/s^2, and x3(0) follows from the flat inverse).
    """

    key: str
    label: str
    assumption: str
    ce_factor: float | str = 1.0  # a number, or the name of a length parameter ("l")
    x3_mode: str = "current"

    def params(self) -> PlantParams:
        p = PlantParams()
        k = getattr(p, self.ce_factor) if isinstance(self.ce_factor, str) else self.ce_factor
        return p.replace(Ce=p.Ce * k)

    def x0(self, x1: float) -> tuple[float, float, float] | None:
        """Initial state for angle ``x1`` (None: the start is on the singular set)."""
        if abs(math.sin(x1)) < 1e-6:
            return None
        if self.x3_mode == "current":
            return (x1, 0.0, 0.5)
        lib = load_library()
        status, x = lib.call_status("flat_inverse", [x1, 0.0, 0.5], self.params().as_array())
        return None if status else (x1, 0.0, float(x[2]))


READINGS = (
    Reading("printed", "as printed", f"Ce = {_CE:g} N m^2/A^2, x3(0) = 0.5 A (the toolkit's "
            "default reading)"),
    Reading("ce_e5", "Ce x 10", f"the exponent is -5: Ce = {10 * _CE:g} (\"x ^-6\" has lost its "
            "base; one decade off)", ce_factor=10.0),
    Reading("lever_arm", "Ce x l", "(1) should read Ce x3^2 / (J l sin^2 x1) (force Ce i^2 / gap^2 "
            "times the lever arm l: the dimensionally consistent torque with Ce in N m^2/A^2), "
            "i.e. the printed model with Ce l in place of Ce", ce_factor="l"),
    Reading("flat_x0", "0.5 = F3(0)", "0.5 is the flat coordinate F3(0) = x1''(0) = 0.5 rad/s^2, "
            "not the current; x3(0) from the flat inverse (3)", x3_mode="flat"),
    Reading("ce_e5_flat_x0", "Ce x 10, 0.5 = F3(0)", f"both of the above: Ce = {10 * _CE:g} and "
            "F3(0) = 0.5 rad/s^2", ce_factor=10.0, x3_mode="flat"),
)


@dataclass
class ReadingResult:
    """The scenarios of one reading and the verdict on each figure's claim."""

    reading: Reading
    x0: tuple | None
    runs: dict = field(default_factory=dict)  # scenario -> SimulationResult
    fig8: dict = field(default_factory=dict)  # x1(0) -> SimulationResult or None
    verdicts: dict = field(default_factory=dict)  # figure -> (bool, text)

    @property
    def reproduces(self) -> bool:
        return all(ok for ok, _ in self.verdicts.values())


def _tracks(res: SimulationResult | None) -> bool:
    return tracks_at_end(res, QUALITATIVE_TOL)


def _describe(res: SimulationResult | None) -> str:
    if res is None:
        return "starts on the singular set (sin x1 = 0): no trajectory"
    if not res.completed:
        return f"stops at {res.t_stop:.3f} s ({res.status})"
    return f"completes, final abs(e) = {res.metrics['final_error']:.1e} rad"


def assess(reading: Reading) -> ReadingResult:
    """Simulate Figs. 2, 5, 8, 9 under ``reading`` and judge each claim."""
    p = reading.params()
    x0 = reading.x0(-0.1)
    out = ReadingResult(reading, x0)
    kw = {"params": p}
    out.runs["fig2_nested_rest_to_rest"] = simulate("nested", "bezier", x0, T_BEZIER, **kw)
    out.runs["fig5_nested_sine"] = simulate("nested", "sine", x0, T_SINE, **kw)
    out.runs["fig9_sliding_sine"] = simulate("sliding", "sine", x0, T_SINE, **kw)
    for a in FIG8_ANGLES:
        s = reading.x0(float(a))
        out.fig8[float(a)] = None if s is None else simulate("nested", "sine", s, T_SINE, **kw)
    r2, r5, r9 = (out.runs[k] for k in ("fig2_nested_rest_to_rest", "fig5_nested_sine",
                                        "fig9_sliding_sine"))
    out.verdicts["Fig. 2-4"] = (_tracks(r2), _describe(r2))
    out.verdicts["Fig. 5-7"] = (_tracks(r5), _describe(r5))
    defined = {a: r for a, r in out.fig8.items() if r is not None}
    n_ok = sum(_tracks(r) for r in defined.values())
    out.verdicts["Fig. 8"] = (n_ok == len(defined), f"{n_ok} of {len(defined)} defined starts "
                              "track (x1(0) = 0 starts on the singular set)")
    out.verdicts["Fig. 9"] = (_tracks(r9), f"sliding mode: {_describe(r9)}")
    return out


def assess_all() -> list[ReadingResult]:
    return [assess(r) for r in READINGS]


def markdown(results: list[ReadingResult]) -> str:
    """The readings section of docs/REPRODUCTION.md."""
    L = ["## Every reading of the ambiguous data", "",
         "Section 4 leaves three things open: the power of ten of Ce (printed "
         f"`{_CE / 1e-6:g} x ^-6`, and with its printed units N m^2/A^2 eq. (1) is not an angular "
         "acceleration, see docs/ERRATA.md), whether 0.5 in the initial state is the current, "
         f"and what `x1(0) = [-0.5, 0.5]` means (taken as the {len(FIG8_ANGLES)} starts "
         "-0.5, -0.4, ..., 0.5 rad, x2(0) = 0, x3(0) as in the reading). Each reading below "
         "is an assumption, labelled; a claim counts as reproduced when the run completes "
         f"with final abs(e) < {QUALITATIVE_TOL:g} rad (the figures' resolution). Stopped "
         "runs are reported by stop reason and time only. The Bezier reference is the "
         "degree-9 rest-to-rest polynomial with t_i = 0, t_f = 7 s in every reading.", "",
         "| reading | assumption | x3(0) at x1(0) = -0.1 | Figs. 2-4 | Figs. 5-7 | Fig. 8 | "
         "Fig. 9 | all |", "|---|---|---|---|---|---|---|---|"]
    for r in results:
        cells = [f"{'yes' if ok else '**no**'}: {txt}" for ok, txt in r.verdicts.values()]
        x3 = f"{r.x0[2]:.4f} A" if r.x0 else "singular"
        L.append(f"| {r.reading.label} | {r.reading.assumption} | {x3} | " + " | ".join(cells)
                 + f" | {'**reproduced**' if r.reproduces else 'not reproduced'} |")
    good = [r.reading.label for r in results if r.reproduces]
    L += ["", "Readings that reproduce every qualitative claim: "
          + (", ".join(good) if good else "none") + ".", "", unit_note(results), ""]
    return "\n".join(L)


def _tracking_starts(r: ReadingResult) -> str:
    ok = [f"{a:+.1f}" for a, res in r.fig8.items() if res is not None and _tracks(res)]
    return ", ".join(ok) if ok else "none"


def unit_note(results: list[ReadingResult]) -> str:
    """What each reading assumes about the printed unit of x3(0) = 0.5 (A), with the
    equilibrium current at x1 = -0.1 rad of its Ce (:func:`equilibrium_current`)."""
    L = ["**The printed unit.** The paper prints x3(0) = 0.5 (A). The readings with "
         "0.5 = F3(0) reproduce the figures only by reading that number as an angular "
         "acceleration in rad/s^2, which contradicts the printed unit (A). A reading that "
         "keeps 0.5 A is more parsimonious when 0.5 A is near the equilibrium current of "
         "its Ce (the current that holds the beam at rest at x1(0) = -0.1 rad, "
         "`maglev_sym.symbolic.equilibrium.equilibrium_current`):", ""]
    for r in results:
        i_eq = equilibrium_current(-0.1, r.reading.params())
        if r.reading.x3_mode == "flat":
            start = (f"x3(0) = {r.x0[2]:.4f} A from the flat inverse" if r.x0 else "singular")
            tail = f"contradicts the printed unit (A); {start}"
        else:
            tail = f"keeps 0.5 A, {100 * (0.5 / i_eq - 1):+.1f} % from the equilibrium current"
        L.append(f"* {r.reading.label}: equilibrium current {i_eq:.4f} A; {tail}; Fig. 8 "
                 f"tracks from x1(0) = {_tracking_starts(r)}.")
    keep = [r for r in results if r.reading.x3_mode == "current"]
    near = min(keep, key=lambda r: abs(0.5 / equilibrium_current(-0.1, r.reading.params()) - 1),
               default=None)
    if near is not None:
        figs = ", ".join(f for f, (ok, _) in near.verdicts.items() if ok) or "none of the figures"
        far = max(FIG8_ANGLES)
        L += ["", f"Of the readings that keep the unit, {near.reading.label} puts 0.5 A closest "
              "to its equilibrium current: one change, to the one printed number whose power "
              f"of ten is visibly garbled. It reproduces {figs}"
              + (": every claim, the more parsimonious reading." if near.reproduces else
                 f", the more parsimonious reading of those; not Fig. 8 as stated, because one "
                 f"fixed 0.5 A is far from the equilibrium current at the larger starts "
                 f"({equilibrium_current(far, near.reading.params()):.4f} A at x1(0) = "
                 f"{far:g} rad).")]
    return "\n".join(L)
