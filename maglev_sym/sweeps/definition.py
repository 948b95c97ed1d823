"""The sweep definition: axis names and kinds, axis helpers, :class:`Sweep`, the table schema."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field

import numpy as np

from ..controllers import controllers
from ..paper.printed import SECTION4
from ..references import REFERENCES
from ..runtime.parameters import PlantParams
from ..runtime.simulation import n_steps_of

__all__ = ["Sweep", "grid", "geom", "values", "uniform", "normal", "AXIS_NAMES", "INPUT_COLUMNS",
           "OUTPUT_COLUMNS", "COLUMN_DOC", "NOT_RUN", "PAPER_X0", "PLANT_NAMES", "GAIN_NAMES",
           "GAIN_DEFAULTS", "REF_NAMES", "REF_DEFAULTS", "STATE_NAMES", "GRID_KINDS",
           "RANDOM_KINDS", "MAX_RUNS", "CHUNK_STEPS", "METRICS", "STRING_COLUMNS", "INT_COLUMNS"]

PAPER_X0 = SECTION4["x0_rest_to_rest"]
PLANT_NAMES = PlantParams.field_names()
GAIN_NAMES = {c.name: c.gains.names for c in controllers().values()}
GAIN_DEFAULTS = {c.name: c.gains_dataclass() for c in controllers().values()}
REF_NAMES = {r.name: r.vector.names for r in REFERENCES.values()}
REF_DEFAULTS = {r.name: r.dataclass() for r in REFERENCES.values()}
STATE_NAMES = ("x1_0", "x2_0", "x3_0")

#: every axis name, in the canonical order (the order of the table's columns and of
#: the Cartesian product: the last grid axis varies fastest)
AXIS_NAMES = (STATE_NAMES + tuple(f"plant.{n}" for n in PLANT_NAMES)
              + tuple(dict.fromkeys(f"gain.{n}" for c in GAIN_NAMES
                                    for n in GAIN_NAMES[c]))
              + tuple(dict.fromkeys(f"ref.{n}" for r in REF_NAMES for n in REF_NAMES[r]))
              + ("Ts", "u_max"))
GRID_KINDS = ("values", "linspace", "geomspace")
RANDOM_KINDS = ("uniform", "normal")
NOT_RUN = -1  # status of a run that did not run (sweep interrupted)
MAX_RUNS = 100_000_000
CHUNK_STEPS = 2e6  # default chunk: at most this many RK4 steps (about 1 s of one core)
OUTPUT_COLUMNS = ("status", "stop_reason", "outcome", "final_error", "rms_error", "max_abs_u",
                  "energy", "t_stop", "tail_rms_error")
METRICS = ("final_error", "rms_error", "max_abs_u", "energy", "t_stop")
STRING_COLUMNS = ("controller", "reference", "stop_reason", "outcome")
INT_COLUMNS = ("run", "sample", "status")
INPUT_COLUMNS = ("run", "sample", "controller", "reference") + AXIS_NAMES

COLUMN_DOC = {
    "run": "row index in the expanded sweep (0-based)",
    "sample": "index of the random draw at this grid point (0 if no random axis)",
    "controller": "registered controller: " + ", ".join(controllers()),
    "reference": "registered reference: " + ", ".join(REFERENCES),
    "x1_0": "initial beam angle x1(0), rad",
    "x2_0": "initial angular velocity x2(0), rad/s",
    "x3_0": "initial current x3(0), A",
    **{f"plant.{n}": f"relative perturbation of the simulated plant's {n} (controller: nominal)"
       for n in PLANT_NAMES},
    **{f"gain.{n}": f"controller gain {n} (empty/nan: not a gain of this row's controller)"
       for c in GAIN_NAMES.values() for n in c},
    **{f"ref.{n}": f"reference parameter {n} (nan: not a parameter of this row's reference)"
       for r in REF_NAMES.values() for n in r},
    "Ts": "zero-order-hold sample period, s (0 = controller at every RK4 stage)",
    "u_max": "voltage limit |u| <= u_max, V (inf = none)",
    "status": "stop reason code (0 completed; maglev_sym.runtime.simulation.STOP_REASONS; -1 not run)",
    "stop_reason": "name of the stop reason (completed, zero_current, ..., not_run)",
    "outcome": "tracked (completed, final |e| -- or tail RMS e with a tail -- < tol), "
               "large_error (completed, above tol), the stop reason, or not_run",
    "final_error": "|x1 - x1*| at the last evaluated step, rad (nan: stopped at t = 0)",
    "rms_error": "RMS of x1 - x1* over the evaluated steps, rad",
    "max_abs_u": "max |u| over the evaluated steps, V",
    "energy": "int u^2 dt up to the stop, V^2 s (for a stopped run it includes the RK4 stages "
              "of the failed step, unlike simulate().metrics['energy'])",
    "t_stop": "time of the failing evaluation, s (t_final if completed)",
    "tail_rms_error": "RMS of x1 - x1* over the last `tail` seconds (only with a tail; nan if "
                      "the run stopped), rad",
}


# --------------------------------------------------------------------------- axis helpers
def grid(lo: float, hi: float, n: int) -> dict:
    """Grid axis: ``n`` evenly spaced values from ``lo`` to ``hi`` (both included)."""
    return {"linspace": [lo, hi, n]}


def geom(lo: float, hi: float, n: int) -> dict:
    """Grid axis: ``n`` geometrically spaced values from ``lo`` to ``hi`` (0 < lo < hi)."""
    return {"geomspace": [lo, hi, n]}


def values(*vals) -> dict:
    """Grid axis: these values."""
    return {"values": list(vals)}


def uniform(lo: float, hi: float) -> dict:
    """Random axis: uniform on [lo, hi)."""
    return {"uniform": [lo, hi]}


def normal(mean: float, std: float) -> dict:
    """Random axis: normal with this mean and standard deviation."""
    return {"normal": [mean, std]}


class _Spaced:
    """A linspace/geomspace grid axis, materialised only when the table is expanded.

    ``len()`` is known from the specification, so the run count of a sweep is checked
    before any value array is allocated (``lin:0,1,1e12`` is refused, not a MemoryError).
    """

    def __init__(self, kind, lo, hi, n):
        self.kind, self.lo, self.hi, self.n = kind, lo, hi, n

    def __len__(self):
        return self.n

    def __array__(self, dtype=None, copy=None):
        f = np.linspace if self.kind == "linspace" else np.geomspace
        return f(self.lo, self.hi, self.n).astype(dtype or float, copy=False)


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def _as_float(v) -> float:
    """``float(v)`` of a number; an integer beyond the float range is +-inf (not an
    OverflowError), so that every range check below sees it as non-finite."""
    try:
        return float(v)
    except OverflowError:
        return math.inf if v > 0 else -math.inf


def _short(v) -> str:
    """``repr(v)`` for a message, cut to 60 characters (a 400-digit integer...)."""
    r = repr(v)
    return r if len(r) <= 60 else r[:57] + "..."


def _finite(v) -> bool:
    return _is_number(v) and math.isfinite(_as_float(v))


def _count(v, lo: int, hi: int) -> int | None:
    """``int(v)`` if ``v`` is an integral number in [lo, hi], else None."""
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        k = int(v)
    elif _finite(v) and float(v) == int(float(v)):
        k = int(float(v))
    else:
        return None
    return k if lo <= k <= hi else None


def _num(name, v, what="value", allow_inf=False):
    if not _is_number(v):
        raise ValueError(f"axis {name!r}: {what} must be a number, got {_short(v)}")
    v = _as_float(v)
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise ValueError(f"axis {name!r}: {what} must be finite, got {v!r}")
    return v


def _no_limit(v) -> bool:
    return v is None or (isinstance(v, str) and v.lower() in ("none", "inf")) or (
        _is_number(v) and math.isinf(_as_float(v)) and v > 0)


def _normalize_axis(name: str, spec):
    """Return ``(kind, payload)`` and the JSON form of one axis; raise on a bad spec."""
    if name == "x3_0" and isinstance(spec, str) and spec == "equilibrium":
        return ("equilibrium", None), "equilibrium"
    if name == "u_max" and _no_limit(spec):
        return ("values", [math.inf]), None
    if _is_number(spec):
        v = _num(name, spec)
        return ("values", [v]), v
    if isinstance(spec, (list, tuple)):
        spec = {"values": list(spec)}
    if not isinstance(spec, dict) or len(spec) != 1:
        raise ValueError(
            f"axis {name!r}: specification must be a number, a list of values or a one-key dict "
            f"{{kind: arguments}} with kind in {GRID_KINDS + RANDOM_KINDS}, got {spec!r}")
    (kind, args), = spec.items()
    if kind not in GRID_KINDS + RANDOM_KINDS:
        raise ValueError(f"axis {name!r}: unknown kind {kind!r}; use one of "
                         f"{GRID_KINDS + RANDOM_KINDS}")
    if not isinstance(args, (list, tuple)):
        raise ValueError(f"axis {name!r}: {kind} takes a list of arguments, got {args!r}")
    args = list(args)
    if kind == "values":
        if not args:
            raise ValueError(f"axis {name!r}: empty list of values (nothing to sweep)")
        if name == "u_max":
            vals = [math.inf if _no_limit(v) else _num(name, v) for v in args]
            return ("values", vals), [None if math.isinf(v) else v for v in vals]
        vals = [_num(name, v) for v in args]
        return ("values", vals), vals
    if kind in ("linspace", "geomspace"):
        if len(args) != 3:
            raise ValueError(f"axis {name!r}: {kind} takes [lo, hi, n], got {args!r}")
        lo, hi = _num(name, args[0], "lo"), _num(name, args[1], "hi")
        # n is counted with len(): at most sys.maxsize here, MAX_RUNS for the whole sweep
        n = _count(args[2], 1, sys.maxsize)
        if n is None:
            raise ValueError(f"axis {name!r}: {kind} needs an integer number of points n >= 1 "
                             f"(a sweep has at most MAX_RUNS = {MAX_RUNS} runs), got "
                             f"{_short(args[2])}"
                             + (" (empty range)" if _finite(args[2]) and args[2] < 1 else ""))
        if not (lo < hi or (n == 1 and lo == hi)):
            raise ValueError(f"axis {name!r}: empty range: {kind} needs lo < hi, got lo = {lo!r}, "
                             f"hi = {hi!r}")
        if kind == "geomspace" and not lo > 0:
            raise ValueError(f"axis {name!r}: geomspace needs 0 < lo, got lo = {lo!r}")
        return ("values", _Spaced(kind, lo, hi, n)), {kind: [lo, hi, n]}
    if len(args) != 2:
        raise ValueError(f"axis {name!r}: {kind} takes 2 arguments, got {args!r}")
    a, b = _num(name, args[0]), _num(name, args[1])
    if kind == "uniform" and not a < b:
        raise ValueError(f"axis {name!r}: empty range: uniform needs lo < hi, got [{a!r}, {b!r}]")
    if kind == "normal" and not b > 0:
        raise ValueError(f"axis {name!r}: normal needs a standard deviation > 0, got {b!r} "
                         "(use a number for a fixed value)")
    return (kind, (a, b)), {kind: [a, b]}


def _as_names(value, allowed, what) -> tuple[str, ...]:
    if isinstance(value, str):
        names = (value,)
    elif isinstance(value, (list, tuple)) and all(isinstance(n, str) for n in value):
        names = tuple(value)
    else:
        raise ValueError(f"{what}: give a name or a list of names of {sorted(allowed)}, got "
                         f"{_short(value)}")
    if not names:
        raise ValueError(f"{what}: give at least one of {sorted(allowed)}")
    for n in names:
        if n not in allowed:
            raise ValueError(f"{what}: unknown name {n!r}; use one of {sorted(allowed)}")
    if len(set(names)) != len(names):
        raise ValueError(f"{what}: repeated names in {list(names)}")
    return names


# --------------------------------------------------------------------------- the definition
@dataclass
class Sweep:
    """Declarative definition of a sweep (validated when built; see the module docstring).

    Parameters
    ----------
    controller : str or list of str
        Registered controller name(s) (``maglev_sym.controllers.controllers()``); a list
        is an outer grid axis.
    reference : str or list of str
        Registered reference name(s) (``maglev_sym.references.REFERENCES``).
    axes : dict
        ``{axis name: specification}``; unnamed axes keep their defaults: x0 = the
        paper's (-0.1, 0, 0.5) (not ``simulate()``'s default, at rest at the reference's
        start: a sweep's table states its x0 in its columns), nominal plant, the paper's
        gains and references, continuous-time control, no voltage limit.
    t_final, dt : float
        Horizon and RK4 step, s (t_final a multiple of dt).
    samples : int
        Random draws per grid point (needs a random axis if > 1).
    seed : int
        Seed of the random axes.
    tol : float
        A completed run with final |e| < tol (rad) -- or, with ``tail``, RMS e over the
        tail window < tol -- is ``"tracked"``.
    tail : float, optional
        Length (s) of a final window [t_final - tail, t_final] over which the RMS
        tracking error is also computed (column ``tail_rms_error``): a steady-state
        measure that a single final sample is not.  Costs a second, shorter C run per
        row (the closed loop is deterministic and causal, so the run to
        t_final - tail is exactly the prefix of the full run).

    Raises
    ------
    ValueError
        Unknown names, empty ranges, malformed specifications (what and why), more
        than :data:`MAX_RUNS` runs (counted from the axis sizes, before any value array
        is allocated).
    """

    controller: object = "nested"
    reference: object = "sine"
    axes: dict = field(default_factory=dict)
    t_final: float = 16.0
    dt: float = 1e-3
    samples: int = 1
    seed: int = 0
    tol: float = 1e-3
    tail: float | None = None

    def __post_init__(self):
        self.controller = _as_names(self.controller, list(controllers()), "controller")
        self.reference = _as_names(self.reference, list(REFERENCES), "reference")
        if not isinstance(self.axes, dict):
            raise ValueError(f"axes must be a dict {{name: specification}}, got {self.axes!r}")
        unknown = [n for n in self.axes if n not in AXIS_NAMES]
        if unknown:
            raise ValueError(f"unknown axis name(s) {unknown}; known: {list(AXIS_NAMES)} "
                             f"(plant parameters: {', '.join(PLANT_NAMES)})")
        for n in self.axes:
            group, _, short = n.partition(".")
            if group == "gain":
                missing = [c for c in self.controller if short not in GAIN_NAMES[c]]
                if missing:
                    raise ValueError(f"axis {n!r} is not a gain of the {' and '.join(missing)} "
                                     "controller in this sweep; sweep the controllers separately")
            if group == "ref":
                missing = [r for r in self.reference if short not in REF_NAMES[r]]
                if missing:
                    raise ValueError(f"axis {n!r} is not a parameter of the {' and '.join(missing)} "
                                     "reference in this sweep")
        for name, v in (("t_final", self.t_final), ("dt", self.dt), ("tol", self.tol)):
            if not (_finite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {_short(v)}")
        self.t_final, self.dt, self.tol = float(self.t_final), float(self.dt), float(self.tol)
        self.n_steps = n_steps_of(self.t_final, self.dt)
        self.n_head = None
        if self.tail is not None:
            if not (_finite(self.tail) and 0 < self.tail < self.t_final):
                raise ValueError(f"tail must be a number in (0, t_final = {self.t_final}), got "
                                 f"{_short(self.tail)}")
            self.tail = float(self.tail)
            k = round(self.tail / self.dt)
            if abs(k * self.dt - self.tail) > 1e-9 * self.tail:
                raise ValueError(f"tail = {self.tail} s is not a multiple of dt = {self.dt} s")
            self.n_head = self.n_steps - k
        # samples > MAX_RUNS would exceed the run limit; a seed is a 64-bit word
        for name, v, lo, hi in (("samples", self.samples, 1, MAX_RUNS),
                                ("seed", self.seed, 0, 2**64 - 1)):
            k = _count(v, lo, hi)
            if k is None:
                raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {_short(v)}")
            setattr(self, name, k)
        self._axes, json_axes = {}, {}
        for n in AXIS_NAMES:  # canonical order
            if n in self.axes:
                self._axes[n], json_axes[n] = _normalize_axis(n, self.axes[n])
        self.axes = json_axes
        if self.n_runs > MAX_RUNS:  # from the axis sizes: nothing is allocated yet
            sizes = ", ".join(f"{k} {len(p)}" for k, (kind, p) in self._axes.items()
                              if kind == "values" and len(p) > 1)
            raise ValueError(
                f"the sweep has {self.n_runs} runs (grid: {len(self.controller)} controller(s) "
                f"x {len(self.reference)} reference(s){', ' + sizes if sizes else ''}; "
                f"samples {self.samples}), more than the limit MAX_RUNS = {MAX_RUNS}; split it "
                "into smaller sweeps")
        if self.samples > 1 and not self.random_axes:
            raise ValueError(f"samples = {self.samples} > 1 but no axis is random (uniform or "
                             "normal): the draws would be identical runs")

    @property
    def random_axes(self) -> list[str]:
        return [n for n, (k, _) in self._axes.items() if k in RANDOM_KINDS]

    @property
    def grid_shape(self) -> tuple[int, ...]:
        """Sizes of the grid axes: controller, reference, then the grid axes."""
        return (len(self.controller), len(self.reference)) + tuple(
            len(p) for k, p in self._axes.values() if k == "values")

    @property
    def n_runs(self) -> int:
        return math.prod(self.grid_shape) * self.samples

    def to_dict(self) -> dict:
        """JSON-serializable definition; ``Sweep.from_dict(s.to_dict())`` rebuilds it."""
        return {"controller": list(self.controller), "reference": list(self.reference),
                "t_final": self.t_final, "dt": self.dt, "samples": self.samples,
                "seed": self.seed, "tol": self.tol, "tail": self.tail, "axes": dict(self.axes)}

    @classmethod
    def from_dict(cls, d: dict) -> Sweep:
        if not isinstance(d, dict):
            raise ValueError(f"a sweep definition must be a JSON object, got {type(d).__name__}")
        unknown = set(d) - {"controller", "reference", "t_final", "dt", "samples", "seed", "tol",
                            "tail", "axes"}
        if unknown:
            raise ValueError(f"unknown sweep field(s) {sorted(unknown)}; known: controller, "
                             "reference, t_final, dt, samples, seed, tol, tail, axes")
        return cls(**d)


