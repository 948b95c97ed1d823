"""What a plant declares, and what the toolkit derives from it.

A :class:`Plant` is a single-input plant ``x' = f0(x) + g(x) u`` whose flat output
``y`` has full relative degree n = dim x and whose flat coordinates have the chain
form ``F_k = x_k`` for k < n.  Its last state (the coil current in both magnetic
plants) enters ``F_n`` through its square, so the inverse map has two branches; the
plant's *gap* (``sin x1`` for the beam balance, ``x1`` for the levitated ball) is the
quantity whose zero makes the magnetic force unbounded.

Everything else -- flat coordinates, h, p, the inverse map, the singular set and the
equilibrium -- is derived generically by :func:`maglev_sym.symbolic.flatness.derive`
(a plant is a declaration: it imports no derivation).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import sympy as sp

from ..spec.vectors import Field, Vector

__all__ = ["Plant", "Threshold"]


@dataclass(frozen=True)
class Threshold:
    """A documented constant of the generated C (``<PREFIX><name>``)."""

    name: str
    value: float
    doc: str


@dataclass(frozen=True, eq=False)  # identity hash: one object per plant
class Plant:
    """Declaration of one plant (see the module docstring).

    Parameters
    ----------
    name : str
        Registry name (``beam_balance``).
    title : str
        One line, for headers and reports.
    prefix : str
        Prefix of every generated C symbol (``maglev_``); ``<prefix>f32`` style names
        are derived from it for the single-precision variant.
    state : tuple of Field
        The state, in C index order; defaults are a nominal admissible point.
    input : Field
        The input (coil voltage).
    params : Vector
        The plant's parameter vector.
    vector_field : callable
        ``vector_field()`` -> sympy.Matrix f(x, u) in the symbols of ``state``,
        ``input`` and ``params``.
    flat_output : sympy.Expr
        The flat output y(x).
    gap : sympy.Expr
        The air-gap function of the state; the plant is undefined where it is 0.
    gap_threshold : Threshold
        ``|gap| >= value`` is required by the C API.
    p_threshold : Threshold
        ``|p| >= value`` is required of the linearizing input.
    texts : dict
        Plant-specific words for the status table (``gap`` for stop reasons, ``gap_c``
        for C comments, ``domain`` for the flat inverse's domain).
    derived_constants : dict
        Named parameter combinations of the source (``alpha1``, ``alpha2``).
    reference_defaults : dict
        Reference name -> default parameter values for this plant (None: the
        reference's own defaults).
    gain_defaults : dict
        Controller name -> default gain values for this plant (absent: the
        controller's declared defaults, which are the paper's, for the beam balance).
    initial_state : tuple of float
        Default initial state of ``simulate`` (empty: the nominal state of ``state``).
    gap_crossable : bool
        True if the state may cross G = 0 (a removable crossing the continuous-time
        simulator integrates through, maglev_sym/codegen/simulator/stages.py); False: it stops on
        the gap (zero_air_gap).
    flat_units : tuple of str
        Units of F1..Fn.
    source : str
        Where the model and its numbers come from.
    measured : tuple of str
        Names of the states a rig measures (the firmware step's measurements; the
        observer of :mod:`maglev_sym.symbolic.observer` estimates the others).
    state_range : tuple of (float, float)
        The physical range of each state, in C index order: outside it the firmware step
        refuses the sample (``ERR_RANGE``), which bounds its inputs and its worst case.
    observer_bandwidth : float
        Default bandwidth of the observer, rad/s (its discrete poles are
        exp(-bandwidth Ts), repeated).
    """

    name: str
    title: str
    prefix: str
    state: tuple[Field, ...]
    input: Field
    params: Vector
    vector_field: Callable[[], sp.Matrix]
    flat_output: sp.Expr
    gap: sp.Expr
    gap_threshold: Threshold
    p_threshold: Threshold
    texts: dict
    derived_constants: dict = field(default_factory=dict)
    reference_defaults: dict = field(default_factory=dict)
    gain_defaults: dict = field(default_factory=dict)
    initial_state: tuple = ()
    #: True if the state may cross G = 0 (the beam through the horizontal, sin x1 = 0):
    #: the continuous-time simulator then integrates through a removable crossing; False
    #: (the ball: x1 < 0 is behind the magnet face) stops on the gap
    gap_crossable: bool = False
    flat_units: tuple[str, ...] = ()
    source: str = ""
    module: str = ""
    measured: tuple[str, ...] = ()
    state_range: tuple[tuple[float, float], ...] = ()
    observer_bandwidth: float = 0.0

    def __post_init__(self):
        # the derived constants must be finite normal numbers: a constraint of the
        # parameter vector (Python dataclass and C validator alike)
        self.params.declare_derived(self.derived_constants)

    # ---------------------------------------------------------------- symbols
    @property
    def state_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(f.symbol for f in self.state)

    @property
    def STATE(self) -> sp.Matrix:  # noqa: N802 (the symbolic state column)
        return sp.Matrix(self.state_symbols)

    @property
    def u(self) -> sp.Symbol:
        return self.input.symbol

    @property
    def n(self) -> int:
        return len(self.state)

    @property
    def measured_indices(self) -> tuple[int, ...]:
        """The indices of the ``measured`` states, in state order (ValueError: none
        declared, or a name that is not a state)."""
        names = [f.name for f in self.state]
        if not self.measured:
            raise ValueError(f"{self.name}: declares no measured states (Plant.measured)")
        unknown = [m for m in self.measured if m not in names]
        if unknown:
            raise ValueError(f"{self.name}: measured states {unknown} are not states {names}")
        return tuple(sorted(names.index(m) for m in self.measured))

    @property
    def current_index(self) -> int:
        """Index of the state entering F_n squared (the current); always the last."""
        return self.n - 1

    @property
    def macro_prefix(self) -> str:
        return self.prefix.upper()

    @property
    def float_prefix(self) -> str:
        """``maglev_`` -> ``maglevf_``: the single-precision API."""
        return self.prefix[:-1] + "f_"

    @property
    def file_stem(self) -> str:
        """``maglev_`` -> ``maglev``: generated file names."""
        return self.prefix[:-1]

    def thresholds(self) -> tuple[Threshold, Threshold]:
        return (self.gap_threshold, self.p_threshold)

    def status_text_fields(self) -> dict:
        """Fields of the status-table texts (:mod:`maglev_sym.spec.status`)."""
        consts = {"prefix": self.macro_prefix, "p_min": self.p_threshold.value,
                  "gap_min": self.gap_threshold.value}
        return dict({k: v.format(**consts) for k, v in self.texts.items()}, **consts)

    def state_vector(self) -> Vector:
        return Vector("x", "x", "state (" + ", ".join(f"{f.name} [{f.unit}]" for f in self.state)
                      + ")", self.state, validated=False)

    def default_reference(self, reference) -> tuple[float, ...]:
        """Default parameter values of ``reference`` for this plant."""
        values = self.reference_defaults.get(reference.name)
        return tuple(reference.vector.defaults) if values is None else tuple(values)

    def default_initial_state(self) -> tuple[float, ...]:
        """``initial_state``, or the nominal state when none is declared."""
        return tuple(self.initial_state) or tuple(f.default for f in self.state)
